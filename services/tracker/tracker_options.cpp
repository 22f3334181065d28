#include "tracker_options.h"

#include <cmath>
#include <cstdint>
#include <string>

namespace lvt::tracker {
namespace {

std::int64_t NsFromMs(double ms) { return static_cast<std::int64_t>(std::llround(ms * 1e6)); }
double MsFromNs(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

}  // namespace

TrackerServiceOptions LoadTrackerServiceOptions(const config::LabConfig& lab,
                                                std::vector<config::ConfigError>& errors) {
  TrackerServiceOptions o;
  config::ServiceKeys keys(lab, "tracker");
  TrackerOptions& c = o.core;
  const std::string grouping = keys.String("grouping", "exposure_time");
  if (grouping == "exposure_time") {
    c.grouping = GroupingMode::kExposureTime;
  } else if (grouping == "frame_seq") {
    c.grouping = GroupingMode::kFrameSeq;
  } else {
    errors.push_back({lab.path.string(),
                      "services.tracker.grouping",
                      "expected \"exposure_time\" or \"frame_seq\", got \"" + grouping + "\"",
                      0});
  }
  c.grouping_tolerance_ns = NsFromMs(
      keys.Number("grouping_tolerance_ms", MsFromNs(c.grouping_tolerance_ns), 0.001, 1000.0));
  // Defaults are TrackerOptions' own, so the file and the core cannot disagree.
  c.max_wait_ns = NsFromMs(keys.Number("max_wait_ms", MsFromNs(c.max_wait_ns), 0.0, 10000.0));
  c.max_extrapolation_ns =
      NsFromMs(keys.Number("max_extrapolation_ms", MsFromNs(c.max_extrapolation_ns), 0.0, 10000.0));
  c.max_wait_wall_ns =
      NsFromMs(keys.Number("max_wait_wall_ms", MsFromNs(c.max_wait_wall_ns), 0.0, 100000.0));
  // `skew_gate` is the name tests/runtime/data/lab_full.toml uses; max_skew_normalized wins.
  c.max_skew_normalized = keys.Number("skew_gate", c.max_skew_normalized, 1e-7, 1.0);
  c.max_skew_normalized = keys.Number("max_skew_normalized", c.max_skew_normalized, 1e-7, 1.0);
  c.leave_one_out = keys.Bool("leave_one_out", c.leave_one_out);
  c.min_rays = static_cast<int>(keys.Int("min_rays", c.min_rays, 2, 16));
  c.intensity_weights = keys.Bool("intensity_weights", c.intensity_weights);
  c.min_points_for_fit =
      static_cast<int>(keys.Int("min_points_for_fit", c.min_points_for_fit, 3, 128));
  c.max_point_fit_rms_m =
      keys.Number("max_point_fit_rms_mm", c.max_point_fit_rms_m * 1e3, 1e-3, 1000.0) * 1e-3;
  c.body_marker_gate_chi2 =
      keys.Number("body_marker_gate_chi2", c.body_marker_gate_chi2, 1e-3, 1e6);
  c.body_consistency_sigmas =
      keys.Number("body_consistency_sigmas", c.body_consistency_sigmas, 1e-3, 100.0);
  c.direct_pose = keys.Bool("direct_pose", c.direct_pose);
  c.min_direct_observations =
      static_cast<int>(keys.Int("min_direct_observations", c.min_direct_observations, 4, 1024));
  c.max_direct_rms_m =
      keys.Number("max_direct_rms_mm", c.max_direct_rms_m * 1e3, 1e-3, 1000.0) * 1e-3;
  c.global_search_after_ns =
      NsFromMs(keys.Number("global_search_after_ms", MsFromNs(c.global_search_after_ns), 0.0, 1e6));
  c.global_search_retry_ns =
      NsFromMs(keys.Number("global_search_retry_ms", MsFromNs(c.global_search_retry_ns), 0.0, 1e6));
  c.image_noise_normalized =
      keys.Number("image_noise_normalized", c.image_noise_normalized, 1e-7, 1.0);
  c.reflection_correction = keys.Bool("reflection_correction", c.reflection_correction);
  c.led_axis_max_age_ns =
      NsFromMs(keys.Number("led_axis_max_age_ms", MsFromNs(c.led_axis_max_age_ns), 0.0, 1e6));
  c.max_reflection_shift_m =
      keys.Number("max_reflection_shift_mm", c.max_reflection_shift_m * 1e3, 1e-3, 1e5) * 1e-3;
  c.reflection_skew_margin_sigmas =
      keys.Number("reflection_skew_margin_sigmas", c.reflection_skew_margin_sigmas, 0.0, 100.0);
  c.max_rotation_std_rad = keys.Number("max_rotation_std_rad", c.max_rotation_std_rad, 1e-6, 3.2);
  c.max_translation_std_m =
      keys.Number("max_translation_std_mm", c.max_translation_std_m * 1e3, 1e-3, 1e4) * 1e-3;
  o.stale_after_periods = keys.Number("stale_after_periods", 2.0, 1.0, 100.0);
  o.summary_period_s = keys.Number("summary_period_s", 5.0, 0.1, 3600.0);
  keys.RejectUnknownKeys();
  errors.insert(errors.end(), keys.errors().begin(), keys.errors().end());
  std::string why;
  if (!c.IsValid(&why)) errors.push_back({lab.path.string(), "services.tracker", why, 0});
  return o;
}

std::vector<config::ConfigError> CheckTrackerConfig(const config::LabConfig& lab) {
  std::vector<config::ConfigError> errors;
  (void)LoadTrackerServiceOptions(lab, errors);
  return errors;
}

std::vector<BodyDefinition> BodiesOf(const config::LabConfig& lab) {
  std::vector<BodyDefinition> out;
  for (const config::BodyConfig& b : lab.bodies)
    out.push_back({b.name, b.marker_ids, b.markers_m, b.led_axes});
  return out;
}

wire::CalibrationFeedSetup TrackerCalibrationFeedSetup(const config::LabConfig& lab) {
  wire::CalibrationFeedSetup setup;
  for (const config::UnitConfig& u : lab.units) setup.units.push_back(u.id);
  setup.lab_units = setup.units;  // one tracker for the whole lab
  setup.take_new_units = true;    // and any unit whose calibration arrives
  setup.metric_prefix = "lvt_tracker";
  return setup;
}

geometry::RigidTransform FloorFromGlobal(const config::LabConfig& lab) {
  if (!lab.floor_frame) return {};
  const config::FloorFrameConfig& f = *lab.floor_frame;
  // The reference structure's axes in the floor frame (config/lab_config.h FloorFrameConfig):
  // its LEDs face `facing` (along -z of the structure frame), its table axis is the floor's up.
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d facing(
      std::cos(f.reference_facing_rad), std::sin(f.reference_facing_rad), 0.0);
  // The same directions in the global frame: the floor's up as the calibration measured it
  // (else the global y axis), the facing the global -z made level.
  const Eigen::Vector3d up_g = f.up_in_global.value_or(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d minus_z = -Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d facing_g = (minus_z - minus_z.dot(up_g) * up_g).normalized();
  Eigen::Matrix3d in_floor, in_global;
  in_floor << facing, facing.cross(up), up;
  in_global << facing_g, facing_g.cross(up_g), up_g;
  geometry::RigidTransform floor_from_global;
  floor_from_global.rotation = in_floor * in_global.transpose();
  floor_from_global.translation = {
      f.reference_position_m.x(), f.reference_position_m.y(), f.reference_height_m};
  return floor_from_global;
}

config::FloorFrameConfig WithMeasuredFloor(config::FloorFrameConfig surveyed,
                                           const calibration::FloorPlaneFit& fit) {
  if (!fit.ok) return surveyed;
  surveyed.up_in_global = fit.up_in_global;
  surveyed.reference_height_m += fit.origin_above_plane_m;
  return surveyed;
}

photogrammetry::ReflectionModel ReflectionModelOf(const config::LabConfig& lab) {
  const geometry::RigidTransform global_from_floor = FloorFromGlobal(lab).Inverse();
  photogrammetry::ReflectionModel model;
  for (const config::SurfaceConfig& s : lab.surfaces) {
    photogrammetry::Surface surface{s.name,
                                    global_from_floor.Apply(s.centre_m),
                                    global_from_floor.rotation * s.normal,
                                    global_from_floor.rotation * s.up,
                                    s.half_width_m,
                                    s.half_height_m,
                                    s.baffle ? 0.0 : s.reflectance,
                                    s.refractive_index};
    (s.baffle ? model.baffles : model.reflectors).push_back(std::move(surface));
  }
  return model;
}

}  // namespace lvt::tracker
