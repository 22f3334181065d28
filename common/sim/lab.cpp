#include "sim/lab.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include "sim/optics.h"
#include "sim/random.h"

namespace lvt::sim {
namespace {

constexpr double kPi = std::numbers::pi;

std::int64_t SecondsToNs(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

bool IsWalkerScenario(const std::string& s) {
  return s == "walker" || s == "runner" || s == "sprinter" || s == "blind-walk";
}

}  // namespace

Lab::Lab(LabSpec spec) : spec_(std::move(spec)) {
  assert(!spec_.units.empty());
  step_ns_ = std::max<std::int64_t>(1000, SecondsToNs(spec_.physics_step_s));
  pulse_ns_ = std::max<std::int64_t>(1000, SecondsToNs(spec_.pulse_period_s));
  for (const UnitSpec& unit_spec : spec_.units) {
    UnitRuntime runtime;
    runtime.unit = std::make_unique<MirrorUnit>(unit_spec);
    runtime.history.emplace_back(0, runtime.unit->state().angle_rad);
    units_.push_back(std::move(runtime));
    unit_ids_.push_back(unit_spec.id);
  }
  if (IsWalkerScenario(spec_.subject.scenario)) {
    walker_ = std::make_unique<Walker>(spec_.subject, spec_.floor, spec_.bodies, spec_.seed);
  }
  structure_ = std::make_unique<StructureRig>(spec_.structure, spec_.floor, spec_.seed);
  // Reflecting surfaces: the floor's mean plane (its few mm of relief do not matter to where a
  // reflection appears) and each panel.
  if (spec_.floor.gloss > 0.0) {
    Reflector floor;
    const Eigen::Vector2d centre = 0.5 * (spec_.floor.min_m + spec_.floor.max_m);
    floor.plane.point_m = {centre.x(), centre.y(), 0.0};
    floor.plane.normal = Eigen::Vector3d::UnitZ();
    floor.half_u_m = 0.5 * (spec_.floor.max_m.x() - spec_.floor.min_m.x());
    floor.half_v_m = 0.5 * (spec_.floor.max_m.y() - spec_.floor.min_m.y());
    floor.reflectance = spec_.floor.gloss;
    floor.refractive_index = spec_.floor.refractive_index;
    floor.is_floor = true;
    reflectors_.push_back(floor);
  }
  for (const ReflectorSpec& panel : spec_.baffles) {
    Reflector b;
    b.plane.point_m = panel.centre_m;
    b.plane.normal = panel.normal.normalized();
    b.u_axis = b.plane.normal.cross(panel.up).normalized();
    b.v_axis = b.u_axis.cross(b.plane.normal);
    b.half_u_m = panel.half_width_m;
    b.half_v_m = panel.half_height_m;
    baffles_.push_back(b);
  }
  for (const ReflectorSpec& panel : spec_.reflectors) {
    Reflector r;
    r.plane.point_m = panel.centre_m;
    r.plane.normal = panel.normal.normalized();
    r.u_axis = r.plane.normal.cross(panel.up).normalized();
    r.v_axis = r.u_axis.cross(r.plane.normal);
    r.half_u_m = panel.half_width_m;
    r.half_v_m = panel.half_height_m;
    r.reflectance = panel.reflectance;
    reflectors_.push_back(r);
  }
}

Lab::UnitRuntime* Lab::FindUnit(int unit_id) {
  for (UnitRuntime& u : units_) {
    if (u.unit->id() == unit_id) return &u;
  }
  return nullptr;
}

const Lab::UnitRuntime* Lab::FindUnit(int unit_id) const {
  for (const UnitRuntime& u : units_) {
    if (u.unit->id() == unit_id) return &u;
  }
  return nullptr;
}

bool Lab::Blocked(const SceneState& scene,
                  const Eigen::Vector3d& from_m,
                  const Eigen::Vector3d& to_m,
                  int skip_body) const {
  if (Occluded(scene.occluders, from_m, to_m, skip_body)) return true;
  for (const Reflector& b : baffles_) {
    const double a = b.plane.SignedDistance(from_m);
    const double c = b.plane.SignedDistance(to_m);
    if ((a > 0.0) == (c > 0.0) || a == c) continue;
    const Eigen::Vector3d cross = from_m + (a / (a - c)) * (to_m - from_m);
    const Eigen::Vector3d offset = cross - b.plane.point_m;
    if (std::abs(offset.dot(b.u_axis)) <= b.half_u_m &&
        std::abs(offset.dot(b.v_axis)) <= b.half_v_m) {
      return true;
    }
  }
  return false;
}

const Lab::UnitRuntime& Lab::Unit(int unit_id) const {
  const UnitRuntime* u = FindUnit(unit_id);
  assert(u != nullptr && "unknown unit id: callers check has_unit() for outside input");
  return *u;
}

const MirrorUnit& Lab::unit(int unit_id) const { return *Unit(unit_id).unit; }

std::int64_t Lab::frame_period_ns(int unit_id) const {
  return SecondsToNs(1.0 / Unit(unit_id).unit->spec().frame_rate_hz);
}

void Lab::Step(std::int64_t t_ns) {
  const double dt = static_cast<double>(step_ns_) * 1e-9;
  while (now_ns_ < t_ns) {
    now_ns_ += step_ns_;
    for (UnitRuntime& u : units_) {
      u.unit->Integrate(dt);
      u.history.emplace_back(now_ns_, u.unit->state().angle_rad);
      while (u.history.size() > 2 && u.history.front().first < now_ns_ - history_ns_) {
        u.history.pop_front();
      }
    }
  }
}

void Lab::CommandServoVelocity(int unit_id, double velocity_rad_s) {
  UnitRuntime* u = FindUnit(unit_id);
  if (u == nullptr || !std::isfinite(velocity_rad_s)) return;  // bad input is refused, not used
  u->unit->CommandVelocity(velocity_rad_s);
}

void Lab::SetMirrorAngle(int unit_id, double angle_rad) {
  UnitRuntime* u = FindUnit(unit_id);
  if (u == nullptr || !std::isfinite(angle_rad)) return;
  u->unit->SetAngle(angle_rad);
  u->history.clear();
  u->history.emplace_back(now_ns_, angle_rad);
}

double Lab::TrueMirrorAngle(int unit_id, std::int64_t t_ns) const {
  const auto& history = Unit(unit_id).history;
  if (t_ns <= history.front().first) return history.front().second;
  if (t_ns >= history.back().first) return history.back().second;
  // Entries are one physics step apart, except where SetMirrorAngle restarted the history.
  auto it = std::lower_bound(
      history.begin(),
      history.end(),
      t_ns,
      [](const std::pair<std::int64_t, double>& e, std::int64_t t) { return e.first < t; });
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double w = static_cast<double>(t_ns - a.first) / static_cast<double>(b.first - a.first);
  return a.second + w * (b.second - a.second);
}

EncoderReading Lab::ReadEncoder(int unit_id, std::int64_t t_ns) const {
  const MirrorUnit& u = *Unit(unit_id).unit;
  EncoderReading reading;
  reading.unit_id = unit_id;
  reading.t_ns = t_ns;
  const double noise = StandardNormal(HashKeys(spec_.seed,
                                               Stream::kEncoderNoise,
                                               static_cast<std::uint64_t>(unit_id),
                                               static_cast<std::uint64_t>(t_ns)));
  reading.count = u.EncoderCount(TrueMirrorAngle(unit_id, t_ns), noise);
  return reading;
}

EncoderReading Lab::FrameSyncEncoder(int unit_id, std::int64_t frame_start_ns) const {
  const EncoderSpec& e = Unit(unit_id).unit->spec().encoder;
  const double jitter = StandardNormal(HashKeys(spec_.seed,
                                                Stream::kEncoderLatchJitter,
                                                static_cast<std::uint64_t>(unit_id),
                                                static_cast<std::uint64_t>(frame_start_ns)));
  const double delay_s =
      std::max(0.0, e.frame_latch_latency_s + e.frame_latch_jitter_std_s * jitter);
  return ReadEncoder(unit_id, frame_start_ns + SecondsToNs(delay_s));
}

SceneState Lab::SceneAt(std::int64_t t_ns) const {
  SceneState scene;
  const double t_s = static_cast<double>(t_ns) * 1e-9;
  if (walker_ && subject_enabled_) walker_->Evaluate(t_s, scene);
  if (structure_->placement().placed) {
    structure_->Evaluate(kStructureFirstId, scene);
  } else if (spec_.subject.scenario == "static-structure" && subject_enabled_ &&
             !spec_.static_positions_m.empty()) {
    // The accuracy-map scenario: the structure visits the 42 positions of figure 6.4 in turn,
    // facing the units' side (-y) square to the floor coordinates.
    StructureRig visiting(spec_.structure, spec_.floor, spec_.seed);
    const auto index = static_cast<std::size_t>(t_s / spec_.subject.static_dwell_s) %
                       spec_.static_positions_m.size();
    visiting.Place(spec_.static_positions_m[index], -0.5 * kPi);
    visiting.Evaluate(kStructureFirstId, scene);
  }
  return scene;
}

double Lab::SpotIntensity(const MirrorUnit& unit,
                          const LightSource& source,
                          const Eigen::Vector3d& towards_m,
                          double unfolded_length_m,
                          double reflectance) const {
  // 3.2: intensity falls with the inverse square of range and with the angle between the
  // LED axis and the direction to the camera (cos^n emission lobe).
  const Eigen::Vector3d direction = (towards_m - source.position_m).normalized();
  const double cosine = source.normal.dot(direction);
  if (cosine <= 0.0) return 0.0;
  const CameraSpec& c = unit.sensor().spec();
  const double range_ratio = c.full_scale_range_m / std::max(unfolded_length_m, 1e-3);
  return kFullScaleIntensity * source.power * range_ratio * range_ratio *
         std::pow(cosine, c.emission_exponent) * reflectance;
}

void Lab::CollectSpots(const UnitRuntime& runtime,
                       const LightSource& source,
                       const SceneState& scene,
                       double mirror_angle_rad,
                       std::vector<LightSpot>& spots,
                       SampleTruth& truth) const {
  const MirrorUnit& unit = *runtime.unit;
  const double mirror_reflectance = unit.sensor().spec().mirror_reflectance;
  // The direct path: source -> unit mirror -> camera.
  const OpticalPath direct = unit.ThroughMirror(source.position_m, mirror_angle_rad);
  if (direct.valid) {
    truth.ideal_su = direct.ideal_su;
    truth.range_m = direct.point_in_camera.z();
    const double intensity = SpotIntensity(
        unit, source, direct.first_bounce_m, direct.unfolded_length_m, mirror_reflectance);
    truth.in_reach =
        intensity > 0.0 && !Blocked(scene, source.position_m, direct.first_bounce_m, source.body);
    if (truth.in_reach && SelspotSensor::InField(direct.ideal_su)) {
      spots.push_back({direct.ideal_su, intensity, direct.point_in_camera.z()});
      truth.direct_path_visible = true;
    }
  }
  // Single-bounce reflections: source -> reflector -> unit mirror -> camera. The camera sees
  // the source's image in the reflector as if it were another source (3.2).
  for (const Reflector& r : reflectors_) {
    if (r.is_floor && floor_covered_) continue;
    if (r.plane.SignedDistance(source.position_m) <= 0.0) continue;
    const Eigen::Vector3d image = r.plane.Reflect(source.position_m);
    const OpticalPath path = unit.ThroughMirror(image, mirror_angle_rad);
    if (!path.valid || !SelspotSensor::InField(path.ideal_su)) continue;
    const double mirror_side = r.plane.SignedDistance(path.first_bounce_m);
    if (mirror_side <= 0.0) continue;
    const double image_side = r.plane.SignedDistance(image);
    const Eigen::Vector3d bounce =
        path.first_bounce_m +
        (mirror_side / (mirror_side - image_side)) * (image - path.first_bounce_m);
    const Eigen::Vector3d offset = bounce - r.plane.point_m;
    if (std::abs(offset.dot(r.u_axis)) > r.half_u_m ||
        std::abs(offset.dot(r.v_axis)) > r.half_v_m) {
      continue;
    }
    const double intensity =
        SpotIntensity(unit,
                      source,
                      bounce,
                      path.unfolded_length_m,
                      mirror_reflectance * SurfaceReflectance(r, source.position_m, bounce));
    if (intensity <= 0.0) continue;
    if (Blocked(scene, source.position_m, bounce, source.body) ||
        Blocked(scene, bounce, path.first_bounce_m, -2)) {
      continue;
    }
    spots.push_back({path.ideal_su, intensity, path.point_in_camera.z()});
    ++truth.reflections;
  }
}

double Lab::SurfaceReflectance(const Reflector& r,
                               const Eigen::Vector3d& source_m,
                               const Eigen::Vector3d& bounce_m) const {
  if (r.refractive_index <= 0.0) return r.reflectance;
  // Specular: the angle of incidence equals the angle of reflection, so the source side alone
  // gives it.
  const double cos_incidence = std::abs((source_m - bounce_m).normalized().dot(r.plane.normal));
  return r.reflectance * Fresnel(cos_incidence, r.refractive_index).unpolarised;
}

std::optional<LightSpot> Lab::BackgroundSpot(int unit_id, double mirror_angle_rad) const {
  const BackgroundSpec& b = spec_.background;
  if (b.intensity <= 0.0) return std::nullopt;
  const MirrorUnit& unit = *Unit(unit_id).unit;
  // The bright direction, seen through the mirror: a distant source has no parallax, so only
  // the virtual camera's rotation M matters (x_c = M (x_o - x_oc), x_o at infinity).
  const Eigen::Vector3d towards_in_global(std::cos(b.elevation_rad) * std::cos(b.azimuth_rad),
                                          std::cos(b.elevation_rad) * std::sin(b.azimuth_rad),
                                          std::sin(b.elevation_rad));
  const Eigen::Vector3d towards_in_camera =
      TrueVirtualCamera(unit_id, mirror_angle_rad).M * towards_in_global;
  if (towards_in_camera.z() <= 0.0) return std::nullopt;  // behind the view
  const double off_axis_rad = std::acos(std::min(1.0, towards_in_camera.z()));
  const double lobe = std::exp(-0.5 * off_axis_rad * off_axis_rad / (b.width_rad * b.width_rad));
  LightSpot spot;
  spot.intensity = b.intensity * unit.sensor().spec().mirror_reflectance * lobe;
  // A broad patch centred on the direction's image; beyond the field only its part on the
  // detector is sensed, whose centroid lies at the nearest edge.
  const Eigen::Vector2d image = unit.sensor().IdealImage(towards_in_camera);
  spot.ideal_su = image.cwiseMax(0.0).cwiseMin(static_cast<double>(kMaxSu));
  spot.range_m = 0.0;  // no single range: the reference range's distortion
  return spot;
}

std::vector<int> Lab::PulseOrder(std::int64_t frame_start_ns) const {
  // The LEDs of the whole lab are pulsed in id order, one per pulse period (SELSPOT-II);
  // every camera sees the same pulse at the same time.
  std::vector<int> ids;
  const SceneState scene = SceneAt(frame_start_ns);
  for (const LightSource& s : scene.sources) ids.push_back(s.marker_id);
  if (plotter_unit_ != 0) ids.push_back(kPlotterMarkerId);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

std::int64_t Lab::FrameExposureEndNs(std::int64_t frame_start_ns) const {
  return frame_start_ns + static_cast<std::int64_t>(PulseOrder(frame_start_ns).size()) * pulse_ns_;
}

CameraFrame Lab::CaptureFrame(int unit_id,
                              std::int64_t frame_start_ns,
                              std::vector<SampleTruth>* samples) const {
  const UnitRuntime& runtime = Unit(unit_id);
  const MirrorUnit& unit = *runtime.unit;
  CameraFrame frame;
  frame.unit_id = unit_id;
  frame.frame_start_ns = frame_start_ns;
  frame.sync_encoder = FrameSyncEncoder(unit_id, frame_start_ns);
  if (samples) samples->clear();
  const std::vector<int> ids = PulseOrder(frame_start_ns);
  const bool plotter_here = plotter_unit_ == unit_id;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const int id = ids[k];
    const std::int64_t t_ns = frame_start_ns + static_cast<std::int64_t>(k) * pulse_ns_;
    SampleTruth truth;
    truth.marker_id = id;
    truth.sample_time_ns = t_ns;
    std::vector<LightSpot> spots;
    if (plotter_here) {
      // Mirror removed: the camera sees only the plotter bed, and on it only the plotter LED.
      if (id == kPlotterMarkerId) {
        LightSource led;
        led.marker_id = id;
        led.position_m = PlotterLedGlobal(unit_id);
        const Eigen::Matrix3d global_from_camera = unit.camera_from_global().transpose();
        led.normal =
            -(global_from_camera * PlotterRotation(unit_id, plotter_distance_index_).col(2));
        const double distance =
            spec_.plotter.distances_m[static_cast<std::size_t>(plotter_distance_index_)];
        const double ratio = distance / unit.sensor().spec().full_scale_range_m;
        led.power = plotter_filter_ * spec_.plotter.led_level / kFullScaleIntensity * ratio * ratio;
        const OpticalPath path = unit.Direct(led.position_m);
        if (path.valid) {
          truth.ideal_su = path.ideal_su;
          truth.range_m = path.point_in_camera.z();
          const double intensity =
              SpotIntensity(unit, led, unit.camera_centre_m(), path.unfolded_length_m, 1.0);
          if (intensity > 0.0 && SelspotSensor::InField(path.ideal_su)) {
            spots.push_back({path.ideal_su, intensity, path.point_in_camera.z()});
            truth.direct_path_visible = true;
          }
        }
      }
    } else if (id != kPlotterMarkerId) {
      const SceneState scene = SceneAt(t_ns);
      const double angle = TrueMirrorAngle(unit_id, t_ns);
      truth.mirror_angle_rad = angle;
      for (const LightSource& source : scene.sources) {
        if (source.marker_id != id) continue;
        // 3.3.2: the LED seems to emit from a point that depends on where it is seen from;
        // here, from this unit's mirror (every path of this unit uses that point).
        LightSource seen = source;
        const Eigen::Matrix3d global_from_body =
            source.body >= 0
                ? scene.bodies[static_cast<std::size_t>(source.body)].global_from_body_rotation
                : Eigen::Matrix3d::Identity();
        seen.position_m = LedEmissionPoint(source,
                                           global_from_body,
                                           unit.MirrorCentreAt(angle),
                                           spec_.led.emission_shift_max_m,
                                           spec_.seed);
        CollectSpots(runtime, seen, scene, angle, spots, truth);
      }
      if (const std::optional<LightSpot> background = BackgroundSpot(unit_id, angle)) {
        spots.push_back(*background);
      }
    }
    const auto key_unit = static_cast<std::uint64_t>(unit_id);
    const auto key_id = static_cast<std::uint64_t>(id);
    const auto key_t = static_cast<std::uint64_t>(t_ns);
    const SensorReading reading = unit.sensor().Read(
        spots,
        StandardNormal(HashKeys(spec_.seed, Stream::kCameraNoiseU, key_unit, key_id, key_t)),
        StandardNormal(HashKeys(spec_.seed, Stream::kCameraNoiseV, key_unit, key_id, key_t)));
    truth.detected = reading.detected;
    truth.mean_su = reading.mean_su;
    truth.noise_std_su = reading.noise_std_su;
    truth.continuous_intensity = reading.continuous_intensity;
    truth.saturated = reading.saturated;
    if (reading.detected) {
      frame.points.push_back({id, t_ns, reading.u_su, reading.v_su, reading.intensity});
    }
    if (samples) samples->push_back(truth);
  }
  return frame;
}

GroundTruth Lab::Truth(std::int64_t t_ns) const {
  GroundTruth truth;
  truth.t_ns = t_ns;
  const SceneState scene = SceneAt(t_ns);
  for (const LightSource& s : scene.sources)
    truth.markers.push_back({s.marker_id, s.position_m, s.normal});
  if (plotter_unit_ != 0) {
    truth.markers.push_back(
        {kPlotterMarkerId, PlotterLedGlobal(plotter_unit_), Eigen::Vector3d::UnitZ()});
  }
  truth.bodies = scene.bodies;
  for (const UnitRuntime& u : units_) {
    MirrorTruth m;
    m.unit_id = u.unit->id();
    m.angle_rad = TrueMirrorAngle(m.unit_id, t_ns);
    const double earlier = TrueMirrorAngle(m.unit_id, t_ns - step_ns_);
    m.velocity_rad_s = (m.angle_rad - earlier) / (static_cast<double>(step_ns_) * 1e-9);
    truth.mirrors.push_back(m);
  }
  return truth;
}

VirtualCameraTruth Lab::TrueVirtualCamera(int unit_id, double physical_angle_rad) const {
  const MirrorUnit& u = *Unit(unit_id).unit;
  const Plane plane = u.MirrorPlaneAt(physical_angle_rad);
  const Eigen::Matrix3d householder =
      Eigen::Matrix3d::Identity() - 2.0 * plane.normal * plane.normal.transpose();
  VirtualCameraTruth v;
  v.M = u.camera_from_global() * householder;
  v.x_oc = plane.Reflect(u.camera_centre_m());
  return v;
}

ThesisUnitParameters Lab::TrueThesisParameters(int unit_id) const {
  const MirrorUnit& u = *Unit(unit_id).unit;
  const Plane plane = u.MirrorPlaneAt(0.0);
  const Eigen::Vector3d& a = u.axis_direction();
  ThesisUnitParameters p;
  // Mirror origin: where the axis meets the reflecting plane (5.2.3).
  const double along = (plane.point_m - u.axis_point_m()).dot(plane.normal) / a.dot(plane.normal);
  p.x_om = u.axis_point_m() + along * a;
  const Eigen::Vector3d z = plane.normal;
  const Eigen::Vector3d x = a.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  p.M_om.row(0) = x;
  p.M_om.row(1) = y;
  p.M_om.row(2) = z;
  p.M_cm = p.M_om * u.camera_from_global().transpose();
  p.x_cm = u.camera_from_global() * (p.x_om - u.camera_centre_m());
  // 5.17: the axis is the mirror y axis turned by -gamma about x: a_m = (0, cos g, -sin g).
  p.gamma_rad = std::atan2(-a.dot(z), a.dot(y));
  return p;
}

void Lab::PlaceStructure(const Eigen::Vector2d& floor_xy_m, double yaw_rad) {
  if (!floor_xy_m.allFinite() || !std::isfinite(yaw_rad)) return;
  structure_->Place(floor_xy_m, yaw_rad);
}

void Lab::RemoveStructure() { structure_->Remove(); }

void Lab::SetTableStep(std::int64_t step) { structure_->SetTableStep(step); }

void Lab::MountPlotter(int unit_id, int distance_index) {
  if (!has_unit(unit_id) || distance_index < 0 ||
      distance_index >= static_cast<int>(spec_.plotter.distances_m.size())) {
    return;
  }
  plotter_unit_ = unit_id;
  plotter_distance_index_ = distance_index;
  plotter_target_m_ = Eigen::Vector2d::Zero();
  plotter_filter_ = 1.0;
}

void Lab::SetPlotterFilter(double transmission) {
  if (transmission > 0.0 && transmission <= 1.0) plotter_filter_ = transmission;
}

void Lab::MovePlotter(const Eigen::Vector2d& target_in_plotter_m) {
  if (!target_in_plotter_m.allFinite()) return;
  plotter_target_m_ = target_in_plotter_m;
}

void Lab::RemovePlotter() { plotter_unit_ = 0; }

Eigen::Matrix3d Lab::PlotterRotation(int unit_id, int /*distance_index*/) const {
  // The bed is set up once per camera (4.2.1) and displaced along its own normal between the
  // two distances, so one small misalignment per unit, in a direction from the seed.
  const double direction =
      2.0 * kPi *
      Uniform01(
          HashKeys(spec_.seed, Stream::kPlotterError, static_cast<std::uint64_t>(unit_id), 999));
  const Eigen::Vector3d axis(std::cos(direction), std::sin(direction), 0.3);
  return Eigen::AngleAxisd(spec_.plotter.misalignment_rad, axis.normalized()).toRotationMatrix();
}

Eigen::Vector3d Lab::PlotterTranslation(int unit_id, int distance_index) const {
  const double distance = spec_.plotter.distances_m[static_cast<std::size_t>(distance_index)];
  return Eigen::Vector3d(
             spec_.plotter.centre_offset_m.x(), spec_.plotter.centre_offset_m.y(), 0.0) +
         PlotterRotation(unit_id, distance_index) * Eigen::Vector3d(0.0, 0.0, distance);
}

Eigen::Vector3d Lab::PlotterLedGlobal(int unit_id) const {
  // Positioning error of the reconditioned plotter (4.2.1: about +-0.2 SU), the same each
  // time the same node is visited.
  const auto key = [](double v) {
    return static_cast<std::uint64_t>(std::llround(v * 1e6) + (1LL << 40));
  };
  Eigen::Vector2d actual = plotter_target_m_;
  for (int k = 0; k < 2; ++k) {
    actual[k] +=
        spec_.plotter.position_error_std_m *
        StandardNormal(HashKeys(spec_.seed,
                                Stream::kPlotterError,
                                key(plotter_target_m_.x()) * 4 + static_cast<std::uint64_t>(k),
                                key(plotter_target_m_.y()),
                                static_cast<std::uint64_t>(plotter_distance_index_)));
  }
  const MirrorUnit& u = *Unit(unit_id).unit;
  const Eigen::Vector3d in_camera = PlotterRotation(unit_id, plotter_distance_index_) *
                                        Eigen::Vector3d(actual.x(), actual.y(), 0.0) +
                                    PlotterTranslation(unit_id, plotter_distance_index_);
  return u.camera_centre_m() + u.camera_from_global().transpose() * in_camera;
}

}  // namespace lvt::sim
