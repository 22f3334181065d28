// The virtual lab (issue 4): units, subjects, calibration rig and plotter, stepped in
// lockstep by the caller. Time is integer nanoseconds of sim time; nothing here reads a
// clock, so a run is a pure function of the spec, the seed and the sequence of calls.
//
// Typical use (labsim, tests):
//   Lab lab(spec);
//   lab.CommandServoVelocity(1, 0.5);
//   lab.Step(t_ns);                                  // advance physics to t_ns
//   CameraFrame f = lab.CaptureFrame(1, t_ns - frame_period_ns);  // a frame that has ended
//   EncoderReading e = lab.ReadEncoder(1, t_ns);
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sim/mirror_unit.h"
#include "sim/scene.h"
#include "sim/spec.h"

namespace lvt::sim {

// One detected LED pulse, as the camera reports it.
struct RawPoint {
  int marker_id = 0;
  std::int64_t sample_time_ns = 0;  // this marker's pulse (markers are pulsed one by one)
  int u_su = 0;                     // 0..4095
  int v_su = 0;
  int intensity = 0;  // 1..15
};

struct EncoderReading {
  int unit_id = 0;
  std::int64_t t_ns = 0;
  std::int64_t count = 0;  // absolute, multi-turn
};

struct CameraFrame {
  int unit_id = 0;
  std::int64_t frame_start_ns = 0;
  std::vector<RawPoint> points;  // detected markers only, in pulse order
  // The count the frame sync interrupt read (Lab::FrameSyncEncoder): what the thesis' system
  // attached to this frame (appendix C). Its t_ns is the true latch instant.
  EncoderReading sync_encoder;
};

struct MarkerTruth {
  int marker_id = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // emission centre, global
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

struct MirrorTruth {
  int unit_id = 0;
  double angle_rad = 0.0;  // physical angle about the true axis
  double velocity_rad_s = 0.0;
};

struct GroundTruth {
  std::int64_t t_ns = 0;
  std::vector<MarkerTruth> markers;
  std::vector<BodyPose> bodies;
  std::vector<MirrorTruth> mirrors;
};

// Virtual camera in eq. 2.4 form, x_c = M (x_o - x_oc), found the physical way: x_oc is the
// real centre reflected across the current mirror plane and M = M_real H with H the
// Householder reflection of that plane (det M = -1).
struct VirtualCameraTruth {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  Eigen::Vector3d x_oc = Eigen::Vector3d::Zero();
};

// A unit's truth in the thesis' parameters at the reference orientation (physical angle 0):
// x_m = M_cm (x_c - x_cm), x_m = M_om (x_o - x_om), M_Theta = M_gamma M_theta M_gamma^-1
// (5.8, 5.9, 5.17-5.19). Mirror frame of 5.2.3: origin where the axis meets the reflecting
// plane, z the normal into real space, x = axis x z, y in the plane of axis and z.
struct ThesisUnitParameters {
  Eigen::Matrix3d M_cm = Eigen::Matrix3d::Identity();
  Eigen::Vector3d x_cm = Eigen::Vector3d::Zero();
  Eigen::Matrix3d M_om = Eigen::Matrix3d::Identity();
  Eigen::Vector3d x_om = Eigen::Vector3d::Zero();
  double gamma_rad = 0.0;
};

// Per-sample detail of a capture, for tests and truth checks.
struct SampleTruth {
  int marker_id = 0;
  std::int64_t sample_time_ns = 0;
  bool detected = false;
  bool direct_path_visible = false;  // the straight path through the unit mirror (or plotter)
  // The straight path reaches the mirror unobstructed with the LED facing it, whether or not
  // its image falls on the detector: the marker is the mirror's to keep in view.
  bool in_reach = false;
  int reflections = 0;  // extra paths via floor / panels that reached the camera
  Eigen::Vector2d ideal_su = Eigen::Vector2d::Zero();  // direct path's pinhole image
  double range_m = 0.0;  // direct path's depth along the camera axis (z_c of the mirror image)
  Eigen::Vector2d mean_su = Eigen::Vector2d::Zero();  // expected reading before noise
  Eigen::Vector2d noise_std_su = Eigen::Vector2d::Zero();
  double continuous_intensity = 0.0;
  bool saturated = false;
  double mirror_angle_rad = 0.0;
};

class Lab {
 public:
  // Precondition: a usable spec from LabSpecFromConfig (validated); asserts on broken invariants.
  explicit Lab(LabSpec spec);

  const LabSpec& spec() const { return spec_; }
  std::int64_t now_ns() const { return now_ns_; }
  std::int64_t frame_period_ns(int unit_id) const;
  std::int64_t pulse_period_ns() const { return pulse_ns_; }
  std::int64_t physics_step_ns() const { return step_ns_; }
  const std::vector<int>& unit_ids() const { return unit_ids_; }
  bool has_unit(int unit_id) const { return FindUnit(unit_id) != nullptr; }
  const MirrorUnit& unit(int unit_id) const;

  // Advances the physics (servos) in fixed steps until now_ns() >= t_ns.
  void Step(std::int64_t t_ns);
  // Velocity command to a unit's servo (the Dynaserv analog input), from now on.
  void CommandServoVelocity(int unit_id, double velocity_rad_s);
  // Sets a mirror at rest at an angle (rig set-up, tests).
  void SetMirrorAngle(int unit_id, double angle_rad);

  // The true physical mirror angle at t (now - history <= t <= now), interpolated.
  double TrueMirrorAngle(int unit_id, std::int64_t t_ns) const;
  EncoderReading ReadEncoder(int unit_id, std::int64_t t_ns) const;
  // The count latched for the frame whose sync (first pulse) is at frame_start_ns, as the
  // thesis read it (appendix C): at the sync plus [sim.encoder] frame_latch_latency_us plus a
  // normal jitter of frame_latch_jitter_us (never before the sync), one draw per unit and
  // frame. The latch instant must be <= now.
  EncoderReading FrameSyncEncoder(int unit_id, std::int64_t frame_start_ns) const;
  // When the frame whose first pulse is at frame_start_ns has pulsed its last LED (one LED
  // per pulse period, every LED of the lab in turn): a camera's frame is complete then.
  std::int64_t FrameExposureEndNs(std::int64_t frame_start_ns) const;
  // The frame whose first pulse is at frame_start_ns. All its pulses must be <= now.
  CameraFrame CaptureFrame(int unit_id,
                           std::int64_t frame_start_ns,
                           std::vector<SampleTruth>* samples = nullptr) const;
  GroundTruth Truth(std::int64_t t_ns) const;
  // Scene (sources, occluders, body poses) at a time.
  SceneState SceneAt(std::int64_t t_ns) const;

  VirtualCameraTruth TrueVirtualCamera(int unit_id, double physical_angle_rad) const;
  ThesisUnitParameters TrueThesisParameters(int unit_id) const;

  // Rig commands. Structure markers get ids structure_first_id .. +15.
  StructureRig& structure() { return *structure_; }
  const StructureRig& structure() const { return *structure_; }
  static constexpr int kStructureFirstId = 101;
  void PlaceStructure(const Eigen::Vector2d& floor_xy_m, double yaw_rad);
  void RemoveStructure();
  void SetTableStep(std::int64_t step);
  // Plotter: mounts it in front of `unit_id`'s camera with the mirror removed, at the
  // plotter distance `distance_index`; the LED is marker kPlotterMarkerId.
  static constexpr int kPlotterMarkerId = 200;
  void MountPlotter(int unit_id, int distance_index);
  void MovePlotter(const Eigen::Vector2d& target_in_plotter_m);
  void RemovePlotter();
  // The variable-density filter of 3.3.1 over the plotter LED: its transmission in (0, 1]
  // (1 = no filter; reset by MountPlotter).
  void SetPlotterFilter(double transmission);
  bool plotter_mounted() const { return plotter_unit_ != 0; }
  // True plotter bed pose: x_c = R x_p + t for the mounted unit and distance.
  Eigen::Matrix3d PlotterRotation(int unit_id, int distance_index) const;
  Eigen::Vector3d PlotterTranslation(int unit_id, int distance_index) const;
  // Subjects on/off (static calibration runs switch the walker off).
  void EnableSubject(bool on) { subject_enabled_ = on; }
  // The residual background light on unit `unit_id`'s detector with its mirror at
  // `mirror_angle_rad` (BackgroundSpec), added to every pulse reading; none if switched off or
  // the bright direction is behind the view.
  std::optional<LightSpot> BackgroundSpot(int unit_id, double mirror_angle_rad) const;
  // Covers the floor with an absorbing mat (no floor reflections) or uncovers it.
  void CoverFloor(bool covered) { floor_covered_ = covered; }

 private:
  struct UnitRuntime {
    std::unique_ptr<MirrorUnit> unit;
    std::deque<std::pair<std::int64_t, double>> history;  // (t_ns, angle) per physics step
  };
  UnitRuntime* FindUnit(int unit_id);
  const UnitRuntime* FindUnit(int unit_id) const;
  std::vector<int> PulseOrder(std::int64_t frame_start_ns) const;  // LED ids, in pulse order
  const UnitRuntime& Unit(int unit_id) const;
  // Light from one source reaching the unit's detector by every path, as detector spots.
  void CollectSpots(const UnitRuntime& unit,
                    const LightSource& source,
                    const SceneState& scene,
                    double mirror_angle_rad,
                    std::vector<LightSpot>& spots,
                    SampleTruth& truth) const;
  double SpotIntensity(const MirrorUnit& unit,
                       const LightSource& source,
                       const Eigen::Vector3d& towards_m,
                       double unfolded_length_m,
                       double reflectance) const;
  Eigen::Vector3d PlotterLedGlobal(int unit_id) const;

  LabSpec spec_;
  std::vector<UnitRuntime> units_;
  std::vector<int> unit_ids_;
  std::int64_t now_ns_ = 0;
  std::int64_t step_ns_ = 100000;
  std::int64_t pulse_ns_ = 100000;
  std::int64_t history_ns_ = 2000000000;
  std::unique_ptr<Walker> walker_;
  std::unique_ptr<StructureRig> structure_;
  bool subject_enabled_ = true;
  bool floor_covered_ = false;
  int plotter_unit_ = 0;
  int plotter_distance_index_ = 0;
  Eigen::Vector2d plotter_target_m_ = Eigen::Vector2d::Zero();
  double plotter_filter_ = 1.0;
  struct Reflector {
    Plane plane;
    Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();
    Eigen::Vector3d v_axis = Eigen::Vector3d::UnitY();
    double half_u_m = 0.0;
    double half_v_m = 0.0;
    double reflectance = 0.0;
    bool is_floor = false;
    // > 0: the reflectance is `reflectance` x the unpolarised Fresnel reflectance of a
    // dielectric of this index at the angle of incidence (the floor: gloss x Fresnel).
    double refractive_index = 0.0;
  };
  double SurfaceReflectance(const Reflector& r,
                            const Eigen::Vector3d& source_m,
                            const Eigen::Vector3d& bounce_m) const;
  std::vector<Reflector> reflectors_;  // the specular floor and panels
  std::vector<Reflector> baffles_;     // light blockers
  bool Blocked(const SceneState& scene,
               const Eigen::Vector3d& from_m,
               const Eigen::Vector3d& to_m,
               int skip_body) const;
};

}  // namespace lvt::sim
