// Shared fixtures for the virtual-lab tests: the committed default labs, read from the
// source tree (deploy/labs), and small edits of them.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "sim/spec_toml.h"

namespace lvt::sim::testing {

inline std::string ReadSourceFile(const std::string& relative) {
  const char* root = std::getenv("LVT_SOURCE_DIR");
  const std::string path = std::string(root ? root : ".") + "/" + relative;
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The folder of the committed labs, to resolve their relative paths (cyclonedds_profile).
inline std::string LabsFolder() {
  const char* root = std::getenv("LVT_SOURCE_DIR");
  return std::string(root ? root : ".") + "/deploy/labs";
}

inline LabSpec LoadLab(const std::string& relative) {
  const std::string text = ReadSourceFile(relative);
  EXPECT_FALSE(text.empty()) << "cannot read " << relative << " (is LVT_SOURCE_DIR set?)";
  const LabSpecResult result = LabSpecFromTomlText(text, relative, LabsFolder());
  EXPECT_TRUE(result.usable()) << result.ErrorText();
  return result.spec;
}

inline LabSpec DefaultLab2() { return LoadLab("deploy/labs/virtual-lab-2.toml"); }
inline LabSpec DefaultLab4() { return LoadLab("deploy/labs/virtual-lab-4.toml"); }

}  // namespace lvt::sim::testing
