#include "mirror_controller_options.h"

#include <algorithm>

namespace lvt::mirror_controller {
namespace {

// "unit[2]": the lab config's key path of the unit's table.
std::string UnitKey(const config::LabConfig& lab, const config::UnitConfig& unit) {
  for (std::size_t i = 0; i < lab.units.size(); ++i)
    if (lab.units[i].id == unit.id) return "unit[" + std::to_string(i) + "]";
  return "unit id " + std::to_string(unit.id);
}

}  // namespace

std::vector<config::ConfigError> ReadServiceConfig(const config::LabConfig& lab,
                                                   const config::UnitConfig& unit,
                                                   const std::string& service_name,
                                                   ServiceConfig& out) {
  config::ServiceKeys keys(lab, service_name);
  std::vector<config::ConfigError> errors;
  const std::string file = lab.path.string();
  const std::string section = "services." + service_name;
  out.unit_id = unit.id;
  out.encoder_rate_hz = unit.encoder_rate_hz;
  out.limits.max_speed_rad_s = unit.mirror_drive.max_speed_rad_s;
  out.limits.max_accel_rad_s2 = unit.mirror_drive.max_accel_rad_s2;
  out.limits.soft_limit_min_rad = unit.mirror_drive.soft_limit_min_rad;
  out.limits.soft_limit_max_rad = unit.mirror_drive.soft_limit_max_rad;
  out.limits.encoder_counts_per_rev = unit.mirror_drive.encoder_counts_per_rev;
  std::string why;
  if (!out.limits.IsValid(&why)) {
    errors.push_back({file, UnitKey(lab, unit), why, 0});
  }

  ControllerParams& p = out.params;
  const ControllerParams d;
  p.frame_rate_hz = unit.frame_rate_hz;
  const std::string start = keys.String("start_mode", "track");
  if (start == "track") {
    p.start_mode = Mode::kTrack;
  } else if (start == "hold") {
    p.start_mode = Mode::kHold;
  } else if (start == "idle") {
    p.start_mode = Mode::kIdle;
  } else if (start == "search") {
    p.start_mode = Mode::kSearch;
  } else {
    errors.push_back({file,
                      section + ".start_mode",
                      "expected \"track\", \"hold\", \"idle\" or \"search\", got \"" + start + "\"",
                      0});
  }
  const std::string centre = keys.String("track_centre", "field");
  if (centre == "field") {
    p.track_centre = ControllerParams::Centre::kExtent;
  } else if (centre == "mean") {
    p.track_centre = ControllerParams::Centre::kMean;
  } else {
    errors.push_back({file,
                      section + ".track_centre",
                      "expected \"field\" or \"mean\", got \"" + centre + "\"",
                      0});
  }
  p.field_half_width = keys.Number("field_half_width", d.field_half_width, 0.01, 1.0);
  p.track_gain_per_s = keys.Number("track_gain_per_s", d.track_gain_per_s, 0.01, 200.0);
  p.dead_band_rad = keys.Number("dead_band_rad", d.dead_band_rad, 0.0, 0.2);
  p.feedforward_gain = keys.Number("feedforward_gain", d.feedforward_gain, 0.0, 2.0);
  p.feedforward_window_s = keys.Number("feedforward_window_s", d.feedforward_window_s, 0.005, 1.0);
  p.feedforward_max_age_s =
      keys.Number("feedforward_max_age_s", d.feedforward_max_age_s, 0.001, 1.0);
  p.image_rate_window_s = keys.Number("image_rate_window_s", d.image_rate_window_s, 0.0, 1.0);
  p.frame_max_age_s = keys.Number("frame_max_age_s", d.frame_max_age_s, 0.001, 1.0);
  p.accel_limit_fraction = keys.Number("accel_limit_fraction", d.accel_limit_fraction, 0.05, 1.0);
  p.position_gain_per_s = keys.Number("position_gain_per_s", d.position_gain_per_s, 0.1, 500.0);
  p.brake_accel_fraction = keys.Number("brake_accel_fraction", d.brake_accel_fraction, 0.05, 1.0);
  p.in_position_tolerance_rad =
      keys.Number("in_position_tolerance_rad", d.in_position_tolerance_rad, 1e-6, 0.1);
  p.settle_velocity_rad_s =
      keys.Number("settle_velocity_rad_s", d.settle_velocity_rad_s, 1e-4, 1.0);
  p.settle_time_s = keys.Number("settle_time_s", d.settle_time_s, 0.0, 5.0);
  p.frame_deadline_periods =
      keys.Number("frame_deadline_periods", d.frame_deadline_periods, 1.0, 100.0);
  p.frame_latency_s = keys.Number("frame_latency_s", d.frame_latency_s, 0.0, 1.0);
  p.encoder_timeout_s = keys.Number("encoder_timeout_s", d.encoder_timeout_s, 0.002, 10.0);
  p.search_after_s = keys.Number("search_after_s", d.search_after_s, 0.0, 10.0);
  p.search_coast_s = keys.Number("search_coast_s", d.search_coast_s, 0.0, 10.0);
  p.search_hold_s = keys.Number("search_hold_s", d.search_hold_s, 0.0, 60.0);
  p.search_3d_max_age_s = keys.Number("search_3d_max_age_s", d.search_3d_max_age_s, 0.0, 60.0);
  p.search_predict_max_s = keys.Number("search_predict_max_s", d.search_predict_max_s, 0.0, 5.0);
  p.search_sweep_speed_rad_s =
      keys.Number("search_sweep_speed_rad_s", d.search_sweep_speed_rad_s, 0.01, 12.0);
  p.search_sweep_half_width_rad =
      keys.Number("search_sweep_half_width_rad", d.search_sweep_half_width_rad, 0.01, 3.2);
  p.search_timeout_s = keys.Number("search_timeout_s", d.search_timeout_s, 0.0, 3600.0);
  out.use_calibration = keys.Bool("use_calibration", true);
  keys.RejectUnknownKeys();
  errors.insert(errors.begin(), keys.errors().begin(), keys.errors().end());
  if (keys.errors().empty() && !p.IsValid(&why)) errors.push_back({file, section, why, 0});
  return errors;
}

std::vector<config::ConfigError> CheckMirrorControllerConfig(const config::LabConfig& lab) {
  std::vector<config::ConfigError> errors;
  for (const config::UnitConfig& unit : lab.units) {
    ServiceConfig config;
    // The section is the same for every unit: its problems are listed once.
    for (config::ConfigError& e : ReadServiceConfig(lab, unit, "mirror_controller", config)) {
      const auto same = [&](const config::ConfigError& f) { return f.ToString() == e.ToString(); };
      if (std::none_of(errors.begin(), errors.end(), same)) errors.push_back(std::move(e));
    }
  }
  return errors;
}

}  // namespace lvt::mirror_controller
