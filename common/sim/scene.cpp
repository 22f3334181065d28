#include "sim/scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <numbers>

#include "sim/random.h"

namespace lvt::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::array<const char*, 7> kSegmentNames = {
    "pelvis", "r_thigh", "r_shank", "r_foot", "l_thigh", "l_shank", "l_foot"};
constexpr double kHipHalfWidthM = 0.09;
constexpr double kThighM = 0.43;
constexpr double kShankM = 0.42;
constexpr double kLedStandoffM = 0.001;  // 3.3.2: emission centre ~1 mm above the LEDs

Eigen::Matrix3d RotX(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d RotY(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Squared distance between segments p1-q1 and p2-q2 (closest points by clamped parameters).
double SegmentSegmentDistanceSquared(const Eigen::Vector3d& p1,
                                     const Eigen::Vector3d& q1,
                                     const Eigen::Vector3d& p2,
                                     const Eigen::Vector3d& q2) {
  const Eigen::Vector3d d1 = q1 - p1;
  const Eigen::Vector3d d2 = q2 - p2;
  const Eigen::Vector3d r = p1 - p2;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  double s = 0.0;
  double t = 0.0;
  if (a <= 1e-18 && e <= 1e-18) return r.squaredNorm();
  if (a <= 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p1 + d1 * s) - (p2 + d2 * t)).squaredNorm();
}

// Table 4.2, nominal and directly measured marker positions (mm), origin at the top centre
// of the central post.
constexpr double kTable42[16][6] = {
    {-220.6, 102.1, -102.5, -223.5, 103.6, -100.9},
    {0.0, 206.2, -102.5, -2.0, 207.2, -103.9},
    {220.6, 102.1, -102.5, 218.4, 102.2, -105.1},
    {324.7, -118.5, -102.5, 321.3, -118.9, -107.2},
    {220.6, -339.1, -102.5, 216.8, -340.4, -105.2},
    {0.0, -443.2, -102.5, -4.3, -443.4, -103.8},
    {-220.6, -339.1, -102.5, -224.3, -338.8, -101.0},
    {-324.7, -118.5, -102.5, -327.8, -117.3, -101.0},
    {-220.6, 426.8, -102.5, -222.5, 427.7, -104.8},
    {220.6, 426.8, -102.5, 219.3, 426.9, -105.3},
    {545.3, 102.1, -102.5, 543.6, 100.5, -109.6},
    {545.3, -339.1, -102.5, 541.9, -340.4, -111.2},
    {220.6, -663.8, -102.5, 216.0, -663.9, -107.5},
    {-220.6, -663.8, -102.5, -225.4, -663.9, -101.0},
    {-545.3, -339.1, -102.5, -549.7, -337.2, -97.9},
    {-545.3, 102.1, -102.5, -547.4, 104.8, -101.5},
};

// The LED axis of a marker on a segment: outward from the segment's long axis.
Eigen::Vector3d SegmentNormal(int segment, const Eigen::Vector3d& marker_in_body) {
  Eigen::Vector3d radial;
  if (segment == 3 || segment == 6) {
    radial = {0.0, marker_in_body.y(), marker_in_body.z() + 0.03};  // foot: long axis along x
  } else {
    radial = {marker_in_body.x(), marker_in_body.y(), 0.0};
  }
  if (radial.norm() < 1e-6) return Eigen::Vector3d::UnitX();
  return radial.normalized();
}

}  // namespace

double FloorHeight(const FloorSpec& floor, double x_m, double y_m) {
  const double k = 2.0 * kPi / floor.height_wavelength_m;
  // Three incommensurate waves: smooth, zero-mean, peak close to the amplitude.
  return floor.height_amplitude_m *
         (0.5 * std::sin(k * x_m + 0.3) * std::cos(0.7 * k * y_m) +
          0.3 * std::sin(0.61 * k * (x_m + y_m) + 1.1) + 0.2 * std::cos(1.37 * k * y_m - 0.4));
}

bool Occluded(const std::vector<Capsule>& occluders,
              const Eigen::Vector3d& p_m,
              const Eigen::Vector3d& q_m,
              int skip_body) {
  for (const Capsule& capsule : occluders) {
    if (capsule.body == skip_body) continue;
    if (SegmentSegmentDistanceSquared(p_m, q_m, capsule.a_m, capsule.b_m) <
        capsule.radius_m * capsule.radius_m) {
      return true;
    }
  }
  return false;
}

std::vector<BodyMarkers> DefaultWalkerBodies() {
  // Clusters of four LEDs on plates facing outwards, right side at -y, left at +y.
  std::vector<BodyMarkers> bodies;
  auto add = [&](const char* name, int first_id, std::vector<Eigen::Vector3d> markers) {
    BodyMarkers body;
    body.name = name;
    for (std::size_t i = 0; i < markers.size(); ++i) {
      body.marker_ids.push_back(first_id + static_cast<int>(i));
    }
    body.markers_m = std::move(markers);
    bodies.push_back(body);
  };
  add("pelvis",
      1,
      {{-0.02, -0.165, 0.04}, {0.06, -0.16, 0.05}, {-0.12, -0.11, 0.09}, {-0.135, -0.06, 0.02}});
  for (int side = 0; side < 2; ++side) {
    const double y = side == 0 ? -1.0 : 1.0;
    const int base = side == 0 ? 5 : 17;
    add(side == 0 ? "r_thigh" : "l_thigh",
        base,
        {{0.03, 0.09 * y, -0.14},
         {-0.03, 0.09 * y, -0.17},
         {0.03, 0.088 * y, -0.27},
         {-0.03, 0.088 * y, -0.30}});
    add(side == 0 ? "r_shank" : "l_shank",
        base + 4,
        {{0.025, 0.065 * y, -0.10},
         {-0.025, 0.065 * y, -0.13},
         {0.025, 0.062 * y, -0.23},
         {-0.025, 0.062 * y, -0.26}});
    add(side == 0 ? "r_foot" : "l_foot",
        base + 8,
        {{0.01, 0.05 * y, -0.04},
         {0.11, 0.05 * y, -0.045},
         {0.06, 0.05 * y, -0.005},
         {-0.05, 0.035 * y, -0.045}});
  }
  return bodies;
}

Walker::Walker(const SubjectSpec& subject,
               const FloorSpec& floor,
               const std::vector<BodyMarkers>& bodies,
               std::uint64_t seed)
    : subject_(subject), floor_(floor) {
  const std::vector<BodyMarkers> defaults = DefaultWalkerBodies();
  bodies_.resize(kSegmentNames.size());
  for (std::size_t k = 0; k < kSegmentNames.size(); ++k) {
    bodies_[k] = defaults[k];
    for (const BodyMarkers& body : bodies) {
      if (body.name == kSegmentNames[k]) bodies_[k] = body;  // the lab config's layout wins
    }
  }
  // Speeds and strides: 1.4 m/s walking, 4 m/s running, 10 m/s sprinting (6.1.1);
  // strides from the usual stride-length / speed relation of each gait.
  const std::string& s = subject.scenario;
  if (s == "runner") {
    speed_ = 4.0;
    stride_m_ = 2.8;
    hip_amplitude_rad_ = 0.6;
    knee_amplitude_rad_ = 1.6;
  } else if (s == "sprinter") {
    speed_ = 10.0;
    stride_m_ = 4.4;
    hip_amplitude_rad_ = 0.8;
    knee_amplitude_rad_ = 2.0;
  } else if (s == "blind-walk") {
    speed_ = 0.8;
    stride_m_ = 1.1;
    hip_amplitude_rad_ = 0.28;
    knee_amplitude_rad_ = 0.9;
  }
  if (subject.speed_m_s > 0.0) {
    stride_m_ *= std::sqrt(subject.speed_m_s / speed_);
    speed_ = subject.speed_m_s;
  }
  // Blind-walk path: a Lissajous-like wander whose phases and rates come from the seed.
  for (int k = 0; k < 4; ++k) {
    const double u = Uniform01(HashKeys(seed, Stream::kBlindWalk, static_cast<std::uint64_t>(k)));
    const double w =
        Uniform01(HashKeys(seed, Stream::kBlindWalk, static_cast<std::uint64_t>(k), 1));
    waypoints_.emplace_back(2.0 * kPi * u, 0.8 + 0.4 * w);
  }
}

void Walker::Track(double t_s, Eigen::Vector2d& position_m, double& heading_rad) const {
  if (subject_.scenario == "blind-walk") {
    const Eigen::Vector2d centre = 0.5 * (subject_.area_min_m + subject_.area_max_m);
    const Eigen::Vector2d half = 0.45 * (subject_.area_max_m - subject_.area_min_m);
    // Rates scaled so the mean speed is about speed_ (rad/s per m/s of wander).
    const double wx1 = 0.15 * waypoints_[0].y() * speed_ / 0.8;
    const double wx2 = 0.37 * waypoints_[1].y() * speed_ / 0.8;
    const double wy1 = 0.23 * waypoints_[2].y() * speed_ / 0.8;
    const double wy2 = 0.51 * waypoints_[3].y() * speed_ / 0.8;
    const double px = waypoints_[0].x(), qx = waypoints_[1].x();
    const double py = waypoints_[2].x(), qy = waypoints_[3].x();
    position_m =
        centre + Eigen::Vector2d(
                     half.x() * (0.7 * std::sin(wx1 * t_s + px) + 0.3 * std::sin(wx2 * t_s + qx)),
                     half.y() * (0.7 * std::sin(wy1 * t_s + py) + 0.3 * std::sin(wy2 * t_s + qy)));
    const double vx =
        half.x() * (0.7 * wx1 * std::cos(wx1 * t_s + px) + 0.3 * wx2 * std::cos(wx2 * t_s + qx));
    const double vy =
        half.y() * (0.7 * wy1 * std::cos(wy1 * t_s + py) + 0.3 * wy2 * std::cos(wy2 * t_s + qy));
    heading_rad = std::atan2(vy, vx);
    return;
  }
  // Straight passes back and forth along the path (turning on the spot at each end).
  const double length = std::max(subject_.path_length_m, 1e-3);
  const double travelled = std::fmod(speed_ * std::max(t_s, 0.0), 2.0 * length);
  const Eigen::Vector2d direction(std::cos(subject_.heading_rad), std::sin(subject_.heading_rad));
  if (travelled <= length) {
    position_m = subject_.start_m + travelled * direction;
    heading_rad = subject_.heading_rad;
  } else {
    position_m = subject_.start_m + (2.0 * length - travelled) * direction;
    heading_rad = subject_.heading_rad + kPi;
  }
}

void Walker::Evaluate(double t_s, SceneState& scene) const {
  Eigen::Vector2d ground;
  double heading = 0.0;
  Track(t_s, ground, heading);
  // Gait phase from distance walked (blind walk: from time at the nominal speed).
  const double phase = 2.0 * kPi * speed_ * t_s / stride_m_;
  const Eigen::Matrix3d pelvis_rotation =
      RotZ(heading + 0.08 * std::sin(phase)) * RotX(0.03 * std::sin(phase));
  struct Segment {
    Eigen::Matrix3d rotation;
    Eigen::Vector3d origin;  // relative to the pelvis origin, before the height shift
    Eigen::Vector3d end;
  };
  std::array<Segment, 7> segments;
  segments[0] = {
      pelvis_rotation, Eigen::Vector3d::Zero(), pelvis_rotation * Eigen::Vector3d(0, 0, 0.5)};
  double lowest = 0.0;
  for (int side = 0; side < 2; ++side) {
    const double leg_phase = phase + (side == 0 ? 0.0 : kPi);
    const double hip = hip_amplitude_rad_ * std::sin(leg_phase);
    const double swing = std::max(0.0, std::cos(leg_phase + 0.3));
    const double knee = 0.09 + knee_amplitude_rad_ * swing * swing;
    const double ankle = 0.15 * std::sin(leg_phase - 0.5);
    const Eigen::Vector3d hip_joint =
        pelvis_rotation * Eigen::Vector3d(0.0, side == 0 ? -kHipHalfWidthM : kHipHalfWidthM, 0.0);
    const Eigen::Matrix3d thigh = pelvis_rotation * RotY(-hip);
    const Eigen::Vector3d knee_joint = hip_joint + thigh * Eigen::Vector3d(0, 0, -kThighM);
    const Eigen::Matrix3d shank = thigh * RotY(knee);
    const Eigen::Vector3d ankle_joint = knee_joint + shank * Eigen::Vector3d(0, 0, -kShankM);
    const Eigen::Matrix3d foot = shank * RotY(-ankle);
    const Eigen::Vector3d toe = ankle_joint + foot * Eigen::Vector3d(0.16, 0, -0.06);
    const Eigen::Vector3d heel = ankle_joint + foot * Eigen::Vector3d(-0.06, 0, -0.07);
    const int base = side == 0 ? 1 : 4;
    segments[base] = {thigh, hip_joint, knee_joint};
    segments[base + 1] = {shank, knee_joint, ankle_joint};
    segments[base + 2] = {foot, ankle_joint, toe};
    lowest = std::min({lowest, toe.z(), heel.z()});
  }
  // The lowest sole point rests on the (uneven) floor: one foot always carries the body.
  const Eigen::Vector3d shift(
      ground.x(), ground.y(), FloorHeight(floor_, ground.x(), ground.y()) - lowest + 0.005);
  const double radii[7] = {0.13, 0.075, 0.05, 0.04, 0.075, 0.05, 0.04};
  const int first_body = static_cast<int>(scene.bodies.size());
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const Segment& segment = segments[k];
    const int body_index = first_body + static_cast<int>(k);
    BodyPose pose;
    pose.name = kSegmentNames[k];
    pose.global_from_body_rotation = segment.rotation;
    pose.global_from_body_translation_m = segment.origin + shift;
    scene.bodies.push_back(pose);
    scene.occluders.push_back({segment.origin + shift, segment.end + shift, radii[k], body_index});
    const BodyMarkers& markers = bodies_[k];
    for (std::size_t i = 0; i < markers.markers_m.size(); ++i) {
      LightSource source;
      source.marker_id = markers.marker_ids[i];
      source.normal = segment.rotation * SegmentNormal(static_cast<int>(k), markers.markers_m[i]);
      source.position_m = pose.global_from_body_translation_m +
                          segment.rotation * markers.markers_m[i] + kLedStandoffM * source.normal;
      source.body = body_index;
      scene.sources.push_back(source);
    }
  }
}

std::vector<Eigen::Vector3d> NominalStructureMarkers() {
  std::vector<Eigen::Vector3d> markers;
  for (const auto& row : kTable42)
    markers.emplace_back(row[0] * 1e-3, row[1] * 1e-3, row[2] * 1e-3);
  return markers;
}

std::vector<Eigen::Vector3d> AsBuiltStructureMarkers(const StructureSpec& spec,
                                                     std::uint64_t seed) {
  std::vector<Eigen::Vector3d> markers;
  for (std::size_t i = 0; i < 16; ++i) {
    const auto& row = kTable42[i];
    if (spec.as_built == "table-4.2") {
      markers.emplace_back(row[3] * 1e-3, row[4] * 1e-3, row[5] * 1e-3);
    } else {
      Eigen::Vector3d p(row[0] * 1e-3, row[1] * 1e-3, row[2] * 1e-3);
      if (spec.as_built == "random") {
        for (int k = 0; k < 3; ++k) {
          p[k] += spec.random_error_std_m *
                  StandardNormal(
                      HashKeys(seed, Stream::kStructureError, i, static_cast<std::uint64_t>(k)));
        }
      }
      markers.push_back(p);
    }
  }
  return markers;
}

StructureRig::StructureRig(const StructureSpec& spec, const FloorSpec& floor, std::uint64_t seed)
    : spec_(spec), floor_(floor), seed_(seed) {
  // The LEDs face -z_s (out of the plate, away from the axis); their emission centres sit
  // the standoff further out (3.3.2).
  for (const Eigen::Vector3d& p : AsBuiltStructureMarkers(spec, seed)) {
    emission_centres_.push_back(p - spec.led_standoff_m * Eigen::Vector3d::UnitZ());
  }
}

void StructureRig::Place(const Eigen::Vector2d& floor_xy_m, double yaw_rad) {
  placement_.placed = true;
  placement_.floor_xy_m = floor_xy_m;
  placement_.yaw_rad = yaw_rad;
  placement_.table_step = 0;
  // Levelling with a bubble leaves a small tilt whose direction depends on where the base
  // stands (same spot, same tilt: the floor is the cause).
  const auto key = [](double v) {
    return static_cast<std::uint64_t>(std::llround(v * 1000.0) + (1LL << 40));
  };
  const double direction =
      2.0 * kPi *
      Uniform01(HashKeys(
          seed_, Stream::kStructureError, 1000 + key(floor_xy_m.x()), key(floor_xy_m.y())));
  level_tilt_ =
      spec_.level_error_rad * Eigen::Vector3d(std::cos(direction), std::sin(direction), 0.0);
}

double StructureRig::NominalTableAngle() const {
  return 2.0 * kPi * static_cast<double>(placement_.table_step) /
         static_cast<double>(spec_.table_steps_per_rev);
}

double StructureRig::TableAngleError(std::int64_t step) const {
  // One physical table wherever the structure stands: its phases come from the lab seed only.
  // Keyed by the step modulo a revolution: the same tooth gives the same error.
  const std::int64_t n = spec_.table_steps_per_rev;
  const auto tooth = static_cast<std::uint64_t>(((step % n) + n) % n);
  const double a = 2.0 * kPi * static_cast<double>(step) / static_cast<double>(n);
  const double p1 = 2.0 * kPi * Uniform01(HashKeys(seed_, Stream::kTableError, 1));
  const double p2 = 2.0 * kPi * Uniform01(HashKeys(seed_, Stream::kTableError, 2));
  return spec_.table_error_once_rad * std::sin(a + p1) +
         spec_.table_error_twice_rad * std::sin(2.0 * a + p2) +
         spec_.table_error_step_std_rad *
             StandardNormal(HashKeys(seed_, Stream::kTableError, 3, tooth));
}

double StructureRig::TableAngle() const {
  return NominalTableAngle() + TableAngleError(placement_.table_step);
}

Eigen::Matrix3d StructureRig::SquareRotationAtZero() const {
  // Columns: x_s = f x up, y_s = up (table axis), z_s = -f, with f the LED facing direction.
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d facing(std::cos(placement_.yaw_rad), std::sin(placement_.yaw_rad), 0.0);
  Eigen::Matrix3d square;
  square.col(0) = facing.cross(up);
  square.col(1) = up;
  square.col(2) = -facing;
  return square;
}

Eigen::Matrix3d StructureRig::RotationAtZero() const {
  Eigen::Matrix3d level = Eigen::Matrix3d::Identity();
  if (level_tilt_.norm() > 0.0) {
    level = Eigen::AngleAxisd(level_tilt_.norm(), level_tilt_.normalized()).toRotationMatrix();
  }
  return level * SquareRotationAtZero();
}

Eigen::Vector3d StructureRig::TableAxis() const { return RotationAtZero().col(1); }

Eigen::Vector3d StructureRig::Origin() const {
  const Eigen::Vector2d& xy = placement_.floor_xy_m;
  return {xy.x(), xy.y(), FloorHeight(floor_, xy.x(), xy.y()) + spec_.post_top_height_m};
}

Eigen::Matrix3d StructureRig::Rotation() const {
  return Eigen::AngleAxisd(TableAngle(), TableAxis()).toRotationMatrix() * RotationAtZero();
}

void StructureRig::Evaluate(int first_id, SceneState& scene) const {
  if (!placement_.placed) return;
  const Eigen::Matrix3d rotation = Rotation();
  const Eigen::Vector3d origin = Origin();
  const int body_index = static_cast<int>(scene.bodies.size());
  BodyPose pose;
  pose.name = "structure";
  pose.global_from_body_rotation = rotation;
  pose.global_from_body_translation_m = origin;
  scene.bodies.push_back(pose);
  // The plate hides markers seen from behind; its faces are handled by the LEDs' emission
  // cone. The post is an occluder.
  scene.occluders.push_back(
      {origin, origin - Eigen::Vector3d(0, 0, spec_.post_top_height_m - 0.1), 0.03, body_index});
  for (std::size_t i = 0; i < emission_centres_.size(); ++i) {
    LightSource source;
    source.marker_id = first_id + static_cast<int>(i);
    source.position_m = origin + rotation * emission_centres_[i];
    source.normal = -rotation.col(2);
    source.power = spec_.led_power;
    source.body = body_index;
    scene.sources.push_back(source);
  }
}

Eigen::Vector3d LedEmissionPoint(const LightSource& source,
                                 const Eigen::Matrix3d& global_from_body,
                                 const Eigen::Vector3d& towards_m,
                                 double shift_max_m,
                                 std::uint64_t seed) {
  if (shift_max_m <= 0.0) return source.position_m;
  // The LED's fixed in-face direction d, in its body frame: an angle drawn per marker from
  // the body axis least parallel to the LED axis, so it turns with the body.
  const Eigen::Vector3d axis_in_body = global_from_body.transpose() * source.normal;
  Eigen::Index least = 0;
  axis_in_body.cwiseAbs().minCoeff(&least);
  const Eigen::Vector3d reference = Eigen::Vector3d::Unit(least);
  const Eigen::Vector3d e1 = (reference - reference.dot(axis_in_body) * axis_in_body).normalized();
  const Eigen::Vector3d e2 = axis_in_body.cross(e1);
  const double beta =
      2.0 * kPi *
      Uniform01(
          HashKeys(seed, Stream::kEmissionCentre, static_cast<std::uint64_t>(source.marker_id)));
  const Eigen::Vector3d d = global_from_body * (std::cos(beta) * e1 + std::sin(beta) * e2);
  // The view direction's component across the LED axis has length sin(alpha); its part along
  // d moves the point, so the shift is +-shift_max_m sin(alpha) and changes sign across the
  // axis (an LED of a multi-LED marker, or a die off its lens axis, outshining the rest on
  // one side, 3.3.2).
  const Eigen::Vector3d w = (towards_m - source.position_m).normalized();
  const Eigen::Vector3d across = w - w.dot(source.normal) * source.normal;
  return source.position_m + shift_max_m * across.dot(d) * d;
}

}  // namespace lvt::sim
