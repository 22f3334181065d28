// The launch plan `lvt up` makes from a lab config (runtime/supervisor.h PlanLaunch).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "config/lab_config.h"
#include "process_util.h"
#include "runtime/supervisor.h"

namespace lvt::runtime {
namespace {

constexpr const char* kTwoUnits = R"([lab]
name = "plan"
dds_domain = 32
[[unit]]
id = 2
camera = "selspot-2"
frame_rate_hz = 200.0
encoder_rate_hz = 1000.0
[unit.mirror_drive]
max_speed_rad_s = 12.566
max_accel_rad_s2 = 25.0
soft_limit_min_rad = -3.1
soft_limit_max_rad = 3.1
encoder_counts_per_rev = 655360
[[unit]]
id = 5
camera = "selspot-5"
frame_rate_hz = 200.0
encoder_rate_hz = 1000.0
[unit.mirror_drive]
max_speed_rad_s = 12.566
max_accel_rad_s2 = 25.0
soft_limit_min_rad = -3.1
soft_limit_max_rad = 3.1
encoder_counts_per_rev = 655360
)";

std::string AllErrors(const config::ConfigResult& r) { return r.ErrorText(); }

TEST(LaunchPlan, ExpandsServicesFromTheConfig) {
  test::ScratchDir dir("plan");
  const auto make_exe = [&](const std::string& name) {
    const auto path = dir.Write(name, "#!/bin/sh\nexit 0\n");
    chmod(path.c_str(), 0755);
  };
  make_exe("lvt-camera-gateway");  // found through the lvt- prefix
  make_exe("tracker");
  make_exe("custom-tool");
  const std::string text = std::string(kTwoUnits) +
                           "[services.camera-gateway]\nper_unit = true\n"
                           "[services.tracker]\ninstances = 2\nargs = [\"--fast\"]\n"
                           "[services.recorder]\nenabled = false\n"
                           "[services.tool]\ncommand = \"custom-tool\"\nrestart = \"no\"\n";
  const config::ConfigResult r =
      config::ParseLabConfig(text, (dir.path() / "lab.toml").string(), dir.path());
  ASSERT_TRUE(r.usable()) << AllErrors(r);
  LaunchOverrides overrides;
  overrides.bin_dir = dir.path();
  overrides.dds_domain = 33;
  const LaunchPlan plan = PlanLaunch(*r.config, overrides);
  ASSERT_TRUE(plan.usable());
  std::vector<std::string> tags;
  for (const ProcessSpec& p : plan.processes) tags.push_back(p.tag());
  EXPECT_EQ(tags,
            (std::vector<std::string>{
                "camera-gateway@2", "camera-gateway@5", "tool@0", "tracker@0", "tracker@1"}));
  EXPECT_EQ(plan.processes[0].executable, (dir.path() / "lvt-camera-gateway").string());
  EXPECT_EQ(plan.processes[2].restart, config::RestartPolicy::kNo);
  const std::vector<std::string> expected_args = {"--config",
                                                  (dir.path() / "lab.toml").string(),
                                                  "--name",
                                                  "tracker",
                                                  "--instance",
                                                  "1",
                                                  "--domain",
                                                  "33",
                                                  "--fast"};
  EXPECT_EQ(plan.processes[4].args, expected_args);

  // A service without an executable is refused, naming its section.
  const config::ConfigResult missing = config::ParseLabConfig(
      std::string(kTwoUnits) + "[services.calibrator]\n[services.x]\ncommand = \"nope\"\n",
      "lab.toml",
      dir.path());
  const LaunchPlan bad = PlanLaunch(*missing.config, overrides);
  EXPECT_FALSE(bad.usable());
  ASSERT_EQ(bad.errors.size(), 2u);
  EXPECT_EQ(bad.errors[0].key_path, "services.calibrator");
  EXPECT_EQ(bad.errors[1].key_path, "services.x.command");
}

}  // namespace
}  // namespace lvt::runtime
