// What is in the virtual lab at an instant: the LED sources (emission centres, facing
// directions, power), the body parts that can hide them, the rigid-body poses, and the
// surfaces that make reflections. Subjects are pure functions of time so any marker can be
// evaluated at its own pulse time.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/spec.h"

namespace lvt::sim {

struct LightSource {
  int marker_id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // emission centre, global
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();     // LED axis, unit
  double power = 1.0;
  int body = -1;  // index into the scene's bodies (its own body never hides it)
};

// A body part as an occluder: the set of points within `radius_m` of segment a-b.
struct Capsule {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
  int body = -1;
};

struct BodyPose {
  std::string name;
  Eigen::Matrix3d global_from_body_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d global_from_body_translation_m = Eigen::Vector3d::Zero();
};

struct SceneState {
  std::vector<LightSource> sources;
  std::vector<Capsule> occluders;
  std::vector<BodyPose> bodies;
};

// Floor height map (figure 6.5 shows a few mm over the measured region): a smooth sum of
// waves, zero mean.
double FloorHeight(const FloorSpec& floor, double x_m, double y_m);

// Does the open segment p-q pass through a capsule of a body other than `skip_body`?
bool Occluded(const std::vector<Capsule>& occluders,
              const Eigen::Vector3d& p_m,
              const Eigen::Vector3d& q_m,
              int skip_body);

// --- Subjects ---

// The default marker clusters on a walker's pelvis, thighs, shanks and feet, in each
// segment's frame (origin at the proximal joint; x forward, y left, z up along the segment
// when standing; the foot's frame at the ankle). Marker ids 1..28.
std::vector<BodyMarkers> DefaultWalkerBodies();

// Gait of a walker/runner/sprinter or blind-mobility random walk (chapter 6 scenarios).
class Walker {
 public:
  Walker(const SubjectSpec& subject,
         const FloorSpec& floor,
         const std::vector<BodyMarkers>& bodies,
         std::uint64_t seed);
  // Appends this subject's sources, capsules and body poses at time t.
  void Evaluate(double t_s, SceneState& scene) const;
  double speed_m_s() const { return speed_; }
  // Pelvis ground-track position and heading at time t.
  void Track(double t_s, Eigen::Vector2d& position_m, double& heading_rad) const;

 private:
  SubjectSpec subject_;
  FloorSpec floor_;
  std::vector<BodyMarkers> bodies_;  // in the order of kSegmentNames, missing ones empty
  double speed_ = 1.4;
  double stride_m_ = 1.4;
  double hip_amplitude_rad_ = 0.35;
  double knee_amplitude_rad_ = 1.0;
  double pelvis_height_m_ = 0.93;
  std::vector<Eigen::Vector2d> waypoints_;  // blind-walk path
};

// --- Calibration rig ---

// The 16-marker structure, nominal (table 4.2 "Nominal", structure frame, m) and as built.
std::vector<Eigen::Vector3d> NominalStructureMarkers();
std::vector<Eigen::Vector3d> AsBuiltStructureMarkers(const StructureSpec& spec, std::uint64_t seed);

struct StructurePlacement {
  bool placed = false;
  Eigen::Vector2d floor_xy_m = Eigen::Vector2d::Zero();
  double yaw_rad = 0.0;
  std::int64_t table_step = 0;
};

class StructureRig {
 public:
  StructureRig(const StructureSpec& spec, const FloorSpec& floor, std::uint64_t seed);
  void Place(const Eigen::Vector2d& floor_xy_m, double yaw_rad);
  void Remove() { placement_.placed = false; }
  void SetTableStep(std::int64_t step) { placement_.table_step = step; }
  const StructurePlacement& placement() const { return placement_; }
  // The table's true angle: the nominal step angle plus its error (TableAngleError).
  double TableAngle() const;
  double NominalTableAngle() const;
  // Angular error of the table at a step (4.2.2: 3.0 arcmin accuracy): once- and twice-per-rev
  // harmonics with phases from the seed plus a fixed random error per step.
  double TableAngleError(std::int64_t step) const;
  // Structure frame to global at table step 0, and the table axis (unit, global).
  Eigen::Matrix3d RotationAtZero() const;
  // The same as the placement intends it: square to the floor axes, without the levelling
  // error (the nominal pose the thesis scored its floor placements against, 6.2.2).
  Eigen::Matrix3d SquareRotationAtZero() const;
  Eigen::Vector3d Origin() const;
  Eigen::Vector3d TableAxis() const;
  // Structure frame to global at the current step.
  Eigen::Matrix3d Rotation() const;
  // Emission centres (as built, with the LED standoff) in the structure frame.
  const std::vector<Eigen::Vector3d>& emission_centres() const { return emission_centres_; }
  // Appends sources (ids first_id .. first_id + 15) and the body pose "structure".
  void Evaluate(int first_id, SceneState& scene) const;

 private:
  StructureSpec spec_;
  FloorSpec floor_;
  std::uint64_t seed_;
  StructurePlacement placement_;
  std::vector<Eigen::Vector3d> emission_centres_;
  Eigen::Vector3d level_tilt_ = Eigen::Vector3d::Zero();
};

// The point an LED seems to emit from, seen from towards_m (3.3.2): its emission centre plus
// shift_max_m (t . d) d, t the unit view direction's part across the LED axis (|t| = sin of
// the view angle off the axis) and d a unit direction in the LED's face, fixed per marker
// (seed, marker id) in its body frame. So at most shift_max_m sin(alpha); 0 switches it off.
Eigen::Vector3d LedEmissionPoint(const LightSource& source,
                                 const Eigen::Matrix3d& global_from_body,
                                 const Eigen::Vector3d& towards_m,
                                 double shift_max_m,
                                 std::uint64_t seed);

}  // namespace lvt::sim
