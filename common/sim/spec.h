// The virtual lab's physical truth: what the [sim] table of a lab config says was built
// (docs/virtual-lab.md lists every parameter, its default and the thesis source).
//
// Nothing here is read by the software under test; only the virtual lab and tests that
// compare a result with the truth use it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "config/config_error.h"

namespace lvt::sim {

// SELSPOT-II class camera, thesis 3.2, 3.3.1, 4.2.1 and 6.1.1.
struct CameraSpec {
  // 30 degree field of view over 4096 SU (6.1.1): d = 2048 / tan(15 deg).
  double principal_distance_su = 7643.2;
  Eigen::Vector2d principal_point_su = {2048.0, 2048.0};
  // Smooth anisotropic distortion (figures 4.2-4.7): coefficients of our own field, in SU at
  // the field edge (see SelspotSensor::Distortion). Defaults give ~1-2 SU near the centre and
  // ~10 SU at the edges.
  double distortion_radial_su = 6.0;      // k r^3 barrel/pincushion of the lens
  double distortion_anisotropy_su = 3.0;  // lateral-effect photodiode "pillow": u t^2, v s^2
  double distortion_tangential_su = 1.5;  // decentring
  double distortion_ripple_su = 1.2;      // low-order waves of the detector's linearity
  double distortion_phase_rad = 0.7;      // makes each camera's field its own
  // Range dependence of the lens' radial term (4.2.1 "Further Work": calibration changes with
  // distance from the camera): the radial coefficient at depth z_c = z is
  // distortion_radial_su (1 + k (z_ref / z - 1)), k = radial_range_coefficient, z_ref =
  // radial_reference_range_m (Brown 1971's variation of distortion with object distance, linear
  // in 1/z). The default z_ref is the harmonic mean of the plotter's 1.5 and 2.5 m, so a table
  // averaged over the two plotter distances is exact at z_ref and nowhere else.
  double radial_range_coefficient = 0.1;
  double radial_reference_range_m = 1.875;
  // Residual non-linearity of the lateral-effect photodiode (resistive-layer non-uniformity,
  // figures 4.2-4.7's rough surfaces; 4.2.1 "aside from a field of view border of 250 camera
  // units ... 2.5 camera units ... +-0.7"): a random field, a sum of plane waves with
  // wavelengths log-uniform in nonlinearity_wavelength_su, rms nonlinearity_rms_su per axis,
  // fixed per camera by nonlinearity_seed (independent of the lab's run seed). Within
  // nonlinearity_border_su of a detector edge it grows linearly to (1 + border_gain) times
  // at the edge (the thesis' "poor data" border).
  double nonlinearity_rms_su = 0.7;
  Eigen::Vector2d nonlinearity_wavelength_su = {100.0, 500.0};  // [shortest, longest]
  std::int64_t nonlinearity_seed = 145;  // the thesis' camera 1 serial number
  double nonlinearity_border_su = 250.0;
  double nonlinearity_border_gain = 2.0;
  // Intensity-dependent bias (3.3.1): shift of the mean at the lowest intensity, near the
  // centre and at the edge; zero at full scale, growing linearly as intensity falls.
  double intensity_bias_centre_su = 1.5;
  double intensity_bias_edge_su = 10.0;
  // Saturation: above full scale the centroid is pulled towards the centre by this many SU
  // per full scale of excess (capped at 3 full scales).
  double saturation_bias_su = 2.0;
  // Intensity: 15 (4-bit full scale) for a straight-on marker of power 1 at this range;
  // inverse square in range, cos^n in emission angle (3.2, figure 3.3).
  double full_scale_range_m = 3.5;
  double emission_exponent = 2.0;
  double detection_threshold = 1.0;  // continuous intensity below which nothing is detected
  // Noise (figure 3.2): std = noise_at_full_scale_su * (15 / intensity)^noise_exponent, so
  // ~0.8 SU at 15 and ~5 SU at 1; per-axis factors (camera 2's v was worse).
  double noise_at_full_scale_su = 0.8;
  double noise_exponent = 0.68;
  Eigen::Vector2d noise_axis_factor = {1.0, 1.0};
  double mirror_reflectance = 0.95;  // gold-coated mirror, 6.1.2
};

// Dynaserv DM1015B direct drive with its velocity loop (6.1.1, figure 6.2).
struct ServoSpec {
  double inertia_kg_m2 = 0.0179;       // 12e-3 rotor + 5.9e-3 mirror and mount
  double max_torque_nm = 15.0;         // rated continuous torque
  double max_speed_rad_s = 12.566;     // 2 rev/s
  double velocity_gain_per_s = 150.0;  // velocity-loop bandwidth G (rad/s per rad/s error)
  double static_friction_nm = 0.05;    // breakaway torque: why the MCC has a dead band
  double coulomb_friction_nm = 0.03;   // running friction
  double initial_angle_rad = 0.0;
};

// Integral encoder: 655,360 counts/rev, +-30 arcsec accuracy, +-2 arcsec repeatability.
struct EncoderSpec {
  std::int64_t counts_per_rev = 655360;
  double periodic_amplitude_rad = 30.0 / 206264.806;
  int periodic_cycles_per_rev = 2;
  double periodic_phase_rad = 0.0;
  double noise_std_rad = 1.0 / 206264.806;  // +-2 arcsec read as 2 sigma
  // The count a camera frame gets (appendix C): the SELSPOT sync interrupt makes M133A send
  // a position read command to the Creonics MCC, so it is latched at the frame sync plus a
  // latency with jitter (Lab::FrameSyncEncoder). The drive's own 1 kHz feed is not delayed.
  double frame_latch_latency_s = 50e-6;
  double frame_latch_jitter_std_s = 5e-6;
};

// One camera/mirror unit as built. The camera looks up (+z) along the mirror axis into a
// mirror at ~45 deg that turns about a near-vertical axis (5.2.3, figure 5.10).
struct UnitSpec {
  int id = 1;
  std::string camera = "selspot";
  double frame_rate_hz = 200.0;
  // Centre of projection of the real camera (global, m).
  Eigen::Vector3d camera_centre_m = {0.0, 0.0, 0.8};
  // Azimuth (from global +x, counter-clockwise seen from above) that the virtual camera
  // looks along at physical mirror angle zero.
  double look_azimuth_rad = 1.5707963267948966;
  // As-built rotation of the real camera away from exactly vertical (rotation vector, rad).
  Eigen::Vector3d camera_misalignment_rad = Eigen::Vector3d::Zero();
  // Mirror: reflecting surface centre this far above the centre of projection along the
  // axis; the axis passes axis_offset_m (horizontal, global x,y) from the camera centre and
  // is tilted by axis_tilt_rad (rotation about global x then y); the mirror normal makes
  // gamma with the plane perpendicular to the axis (45 deg by design); the reflecting
  // surface sits mirror_offset_m from the axis along its normal (mirror centre offset).
  double mirror_height_m = 0.085;
  Eigen::Vector2d axis_offset_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d axis_tilt_rad = Eigen::Vector2d::Zero();
  double gamma_rad = 0.7853981633974483;
  double mirror_offset_m = 0.0;
  double mirror_radius_m = 0.0762;  // 15.24 cm circular optical flat, 6.1.2
  CameraSpec camera_model;
  ServoSpec servo;
  EncoderSpec encoder;
};

// A flat specular surface that makes marker reflections (3.2, figure 3.5).
struct ReflectorSpec {
  std::string name = "panel";
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // in-plane direction of half_height
  double half_width_m = 0.5;
  double half_height_m = 0.5;
  double reflectance = 0.5;
};

// Floor: z = height(x, y), a few mm of smooth unevenness (figure 6.5), optionally specular.
struct FloorSpec {
  double height_amplitude_m = 0.003;
  double height_wavelength_m = 3.0;
  // Specular reflectance = gloss x Fresnel(angle of incidence, refractive_index), unpolarised
  // (optics.h). n = 1.5 (linoleum, vinyl, floor wax: 1.45-1.55) gives 0.04 straight on and
  // 0.22-0.51 at the 73-83 deg of the lab's floor reflections; gloss is the fraction of that
  // which stays in the mirror direction (a polished floor's 85 deg sheen relative to the black
  // glass gloss standard). gloss = 0: a matt floor, no floor reflections.
  double refractive_index = 1.5;
  double gloss = 0.95;
  Eigen::Vector2d min_m = {-3.0, -4.0};
  Eigen::Vector2d max_m = {10.3, 7.0};
};

// Calibration structure (tables 4.1, 4.2) on its rotary table (36000 steps/rev).
struct StructureSpec {
  // "table-4.2": as built = the directly measured positions of table 4.2;
  // "nominal": as built = nominal; "random": nominal + N(0, random_error_std_m) per axis.
  std::string as_built = "table-4.2";
  double random_error_std_m = 0.0025;
  double led_standoff_m = 0.001;    // emission centre above the LED surface, 3.3.2
  double post_top_height_m = 1.0;   // above the floor at the placement
  double level_error_rad = 0.0015;  // table axis tilt after levelling with a bubble
  std::int64_t table_steps_per_rev = 36000;
  double led_power = 1.0;
  // Rotary table angular error (4.2.2: Daedal Series 2000, accuracy 3.0 arcmin, repeatability
  // 0.2 arcmin): true angle = nominal + A1 sin(a + p1) + A2 sin(2 a + p2) + s N(step), a the
  // nominal angle, p1, p2 fixed by the seed (the worm wheel's eccentricity and ovality), N a
  // fixed draw per step (tooth-to-tooth irregularity, the same on every visit).
  double table_error_once_rad = 110.0 / 206264.806;
  double table_error_twice_rad = 40.0 / 206264.806;
  double table_error_step_std_rad = 10.0 / 206264.806;
};

// Every LED of the lab (3.3.2): the effective emission point moves with the direction it is
// seen from. Seen at angle alpha off its axis, it lies shifted by
// emission_shift_max_m sin(alpha) along a direction in the LED's face fixed per LED
// (LedEmissionPoint in scene.h).
struct LedSpec {
  double emission_shift_max_m = 0.00025;
};

// X-Y plotter for the internal calibration (4.2.1).
struct PlotterSpec {
  std::vector<double> distances_m = {1.5, 2.5};
  int grid_nodes = 51;
  double coverage = 0.96;  // fraction of the field of view the grid spans
  // The plotter LED is driven so a straight-on view at the nominal distance reads this
  // continuous intensity (the SELSPOT-II LED intensity servo of 1.3 did the same job).
  double led_level = 12.0;
  double misalignment_rad = 0.004;  // bed not exactly perpendicular to z_c
  Eigen::Vector2d centre_offset_m = {0.003, -0.002};
  double position_error_std_m = 0.00005;  // re-conditioned Gerber plotter, 4.2.1
  // The intensity run of 3.3.1: at filter_grid_nodes^2 positions of the first distance's
  // grid (same coverage), the LED read through a variable-density filter at each of these
  // transmissions; 1 is the plotter run's own intensity, the reference. Empty: no run.
  std::vector<double> filter_transmissions = {1.0, 0.8, 0.62, 0.47, 0.35, 0.25, 0.17, 0.11};
  int filter_grid_nodes = 17;
};

struct PlacementSpec {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  // floor x, y of the table axis
  double yaw_rad = 0.0;  // structure marker normal azimuth at table step 0
};

// The calibration protocol `lvt sim calibration-data` follows (6.2.2).
struct CalibrationRunSpec {
  int frames_per_observation = 100;
  std::vector<PlacementSpec> placements;
  std::vector<std::int64_t> table_steps = {-3000, 0, 3000};
  std::vector<double> mirror_offsets_rad = {-0.0873, 0.0, 0.0873};
  // A light-absorbing mat over the floor during the run (3.2: "applying a light absorptive
  // material to the surface"), so floor reflections do not bias the averaged points. Off by
  // default: the thesis' calibration (6.2.2) had none.
  bool floor_covered = false;  // the thesis calibrated on its bare floor (6.2.2)
  // Distances the lab measures on the as-built structure (caliper between LED centres): pairs
  // of structure marker numbers (1..16, table 4.2). No camera sees the structure's scale;
  // these give it. Default: the four diameters of each circle.
  std::vector<std::pair<int, int>> measured_distances = {
      {1, 5}, {2, 6}, {3, 7}, {4, 8}, {9, 13}, {10, 14}, {11, 15}, {12, 16}};
  // Std of one such measurement. Not the caliper's 0.1 mm: its jaws touch the LED domes, not
  // the emission centres 1 mm above the surface and within 0.25 mm of the axis (3.3.2), so
  // each end is found by eye to ~0.25 mm: 0.25 sqrt 2 = 0.35 mm, plus the 0.6-1.3 m span of a
  // beam caliper, ~0.4 mm.
  double distance_std_m = 0.0004;
};

// A moving or static subject (chapter 6 uses cases).
struct SubjectSpec {
  // "walker", "runner", "sprinter", "blind-walk", "static-structure" or "none".
  std::string scenario = "walker";
  double speed_m_s = 0.0;  // 0: the scenario's default (1.4, 4, 10, 0.8)
  Eigen::Vector2d start_m = {-0.5, 1.5};
  double heading_rad = 0.0;
  double path_length_m = 8.3;               // 7.3 m area plus run-in and run-out
  Eigen::Vector2d area_min_m = {0.0, 0.0};  // blind-mobility random walk area
  Eigen::Vector2d area_max_m = {7.3, 3.0};
  double static_dwell_s = 2.0;  // static-structure: time at each of the 42 positions
};

// A rigid body of the lab config's [[body]] list, as the virtual lab attaches markers.
struct BodyMarkers {
  std::string name;
  std::vector<int> marker_ids;
  std::vector<Eigen::Vector3d> markers_m;  // body frame
};

// Background light (3.2: "general background illumination ... the most insidious"): the part
// of the ambient light that the SELSPOT-II's subtraction of the level measured between LED
// pulses leaves in a pulse reading (lamp ripple between the ambient sample and the pulse,
// people and objects moving in the lit room). It enters through the unit mirror like the
// markers' light and lands as a broad patch on the detector, so it pulls every reading toward
// the patch's centroid by background / (signal + background). Modelled as light from one
// distant bright direction (a window or a lamp bank): residual intensity at the detector
// = intensity x mirror reflectance x exp(-a^2 / (2 width^2)), a the angle between the virtual
// camera's axis and that direction; the patch's centroid is that direction's pinhole image,
// moved onto the detector's nearest edge when the direction is outside the field.
struct BackgroundSpec {
  // 4-bit intensity units (15 = full scale) when looking straight at it. Sized by what 3.2
  // reports: moving objects outside the view shifted the calibrated origin "a few
  // millimeters", the blinds behind the cameras "significantly"; switched off entirely, this
  // background moves the LVT calibration's x_om by 6-12 mm (0.03 moved it ~5 cm).
  double intensity = 0.01;
  double azimuth_rad = 1.0471975511965976;  // 60 deg: a window on the far (+y) wall, to the +x side
  double elevation_rad = 0.2617993877991494;  // 15 deg above the horizontal
  double width_rad = 0.5235987755982988;      // 30 deg: how far off the axis it still reaches
};

struct LabSpec {
  std::string lab_name = "virtual-lab";
  std::uint64_t seed = 1;
  double pulse_period_s = 100e-6;  // SELSPOT LED pulse spacing, ~100 us
  double physics_step_s = 100e-6;  // servo integration step
  std::vector<UnitSpec> units;
  std::vector<ReflectorSpec> reflectors;
  // Low light baffles between units and subject (figure 3.5): rectangles that block light
  // (same geometry fields as a reflector; reflectance unused).
  std::vector<ReflectorSpec> baffles;
  FloorSpec floor;
  BackgroundSpec background;
  StructureSpec structure;
  PlotterSpec plotter;
  CalibrationRunSpec calibration;
  SubjectSpec subject;
  LedSpec led;
  std::vector<BodyMarkers> bodies;
  // The 42 static positions of figure 6.4 (floor x, y).
  std::vector<Eigen::Vector2d> static_positions_m;
};

struct LabSpecResult {
  LabSpec spec;
  // Every problem of the file, each naming the key and line, e.g.
  // "lab.toml: sim.unit[1].gamma_deg: expected a number in [-90, 90], got "x" (line 40)".
  std::vector<config::ConfigError> errors;
  bool usable() const { return errors.empty(); }
  std::string ErrorText() const;  // one error per line
};

// What a run may change of the file's [sim] without editing it (lvt-labsim --scenario/--seed,
// lvt demo --scenario).
struct SpecOverrides {
  std::string scenario;  // empty: the file's [sim.subject] scenario
  std::optional<std::uint64_t> seed;
};

// The 42 floor positions of figure 6.4: a 7 x 6 grid over the 7.3 m x 3 m area.
std::vector<Eigen::Vector2d> DefaultStaticPositions(const Eigen::Vector2d& area_min_m,
                                                    const Eigen::Vector2d& area_max_m);

}  // namespace lvt::sim
