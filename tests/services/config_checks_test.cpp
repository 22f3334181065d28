// The DDS-free checks of the services' [services.*] sections (tracker_options.h,
// gateway_options.h, mirror_controller_options.h), as `lvt check-config` runs them: a clean
// lab config has no problem; a wrong value and a misspelt key are each reported with the
// key's path and line; a section shared by every unit is reported once.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "config/lab_config.h"
#include "gateway_options.h"
#include "mirror_controller_options.h"
#include "tracker_options.h"

namespace lvt {
namespace {

std::string Units() {
  std::string t = "[lab]\nname = \"checks\"\ndds_domain = 0\n";
  for (int id = 1; id <= 2; ++id) {
    t += "\n[[unit]]\nid = " + std::to_string(id) + "\ncamera = \"selspot-" + std::to_string(id) +
         "\"\nframe_rate_hz = 200.0\nencoder_rate_hz = 1000.0\n"
         "[unit.mirror_drive]\nmax_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\n"
         "soft_limit_min_rad = -3.1\nsoft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n";
  }
  return t;
}

config::LabConfig Lab(const std::string& sections) {
  const config::ConfigResult r = config::ParseLabConfig(Units() + sections, "lab.toml", ".");
  EXPECT_TRUE(r.usable()) << r.ErrorText();
  return r.config.value_or(config::LabConfig{});
}

std::string Text(const std::vector<config::ConfigError>& errors) {
  std::string text;
  for (const config::ConfigError& e : errors) text += e.ToString() + "\n";
  return text;
}

// 1-based line of the first line of `text` starting with `prefix`.
int LineOf(const std::string& text, const std::string& prefix) {
  int line = 1;
  for (std::size_t at = 0; at < text.size(); ++line) {
    if (text.compare(at, prefix.size(), prefix) == 0) return line;
    const std::size_t next = text.find('\n', at);
    if (next == std::string::npos) break;
    at = next + 1;
  }
  return 0;
}

void ExpectError(const std::vector<config::ConfigError>& errors,
                 const std::string& key_path,
                 int line) {
  for (const config::ConfigError& e : errors)
    if (e.key_path == key_path) {
      EXPECT_EQ(e.file, "lab.toml");
      EXPECT_EQ(e.line, line) << e.ToString();
      return;
    }
  ADD_FAILURE() << "no error at " << key_path << " in:\n" << Text(errors);
}

TEST(ConfigChecks, ACleanLabHasNoProblem) {
  const config::LabConfig lab =
      Lab("\n[services.tracker]\nmax_wait_ms = 80.0\n"
          "\n[services.camera_gateway]\nmin_intensity = 3\n"
          "\n[services.mirror_controller]\nstart_mode = \"hold\"\n");
  EXPECT_TRUE(tracker::CheckTrackerConfig(lab).empty()) << Text(tracker::CheckTrackerConfig(lab));
  EXPECT_TRUE(camera_gateway::CheckCameraGatewayConfig(lab).empty())
      << Text(camera_gateway::CheckCameraGatewayConfig(lab));
  EXPECT_TRUE(mirror_controller::CheckMirrorControllerConfig(lab).empty())
      << Text(mirror_controller::CheckMirrorControllerConfig(lab));
}

TEST(ConfigChecks, TheTrackersSection) {
  const std::string sections = "\n[services.tracker]\nmax_wait_ms = -5.0\nmax_wiat_ms = 80.0\n";
  const std::vector<config::ConfigError> errors = tracker::CheckTrackerConfig(Lab(sections));
  const std::string text = Units() + sections;
  ExpectError(errors, "services.tracker.max_wait_ms", LineOf(text, "max_wait_ms"));
  ExpectError(errors, "services.tracker.max_wiat_ms", LineOf(text, "max_wiat_ms"));
}

TEST(ConfigChecks, TheCameraGatewaysSection) {
  const std::string sections =
      "\n[services.camera_gateway]\ndriver = \"replay\"\nsaturation_levle = 12\n";
  const std::vector<config::ConfigError> errors =
      camera_gateway::CheckCameraGatewayConfig(Lab(sections));
  const std::string text = Units() + sections;
  ExpectError(errors, "services.camera_gateway.replay_file", 0);  // required by driver = replay
  ExpectError(errors, "services.camera_gateway.saturation_levle", LineOf(text, "saturation_levle"));
}

TEST(ConfigChecks, TheMirrorControllersSectionOnceForAllUnits) {
  const std::string sections =
      "\n[services.mirror_controller]\ntrack_gain_per_s = -3.0\ntrack_centre = \"middle\"\n"
      "dead_bnad_rad = 0.01\n";
  const std::vector<config::ConfigError> errors =
      mirror_controller::CheckMirrorControllerConfig(Lab(sections));
  const std::string text = Units() + sections;
  ExpectError(
      errors, "services.mirror_controller.track_gain_per_s", LineOf(text, "track_gain_per_s"));
  ExpectError(errors, "services.mirror_controller.track_centre", 0);
  ExpectError(errors, "services.mirror_controller.dead_bnad_rad", LineOf(text, "dead_bnad_rad"));
  EXPECT_EQ(errors.size(), 3u) << "two units, one section:\n" << Text(errors);
}

}  // namespace
}  // namespace lvt
