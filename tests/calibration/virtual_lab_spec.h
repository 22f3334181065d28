// The default virtual lab's [sim] (deploy/labs/virtual-lab-2.toml), for calibration tests that
// run the lab in process. Failures are test failures (the spec then comes back default).
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "config/lab_config.h"
#include "sim/spec_toml.h"

namespace lvt::calibration::testing {

inline sim::LabSpec LoadVirtualLab2() {
  const char* dir = std::getenv("LVT_SOURCE_DIR");
  const std::string path = std::string(dir ? dir : ".") + "/deploy/labs/virtual-lab-2.toml";
  const config::ConfigResult lab = config::LoadLabConfig(path);
  EXPECT_TRUE(lab.usable()) << lab.ErrorText();
  if (!lab.usable()) return {};
  const sim::LabSpecResult r = sim::LabSpecFromConfig(*lab.config);
  EXPECT_TRUE(r.usable()) << r.ErrorText();
  return r.spec;
}

}  // namespace lvt::calibration::testing
