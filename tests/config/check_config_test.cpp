// `lvt check-config` as a lab engineer runs it: the shipped labs pass, and a misspelt key in
// any [services.*] section or in [sim] is refused with the key path and its line, exit 78.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <string>

#include "process_util.h"

namespace {

using lvt::test::BinaryDir;
using lvt::test::ScratchDir;
using lvt::test::SourceDir;
using namespace std::chrono_literals;

struct CheckRun {
  int code = -1;
  std::string output;
};

CheckRun CheckConfig(const std::filesystem::path& file) {
  lvt::runtime::Subprocess lvt(
      {(BinaryDir() / "bin" / "lvt").string(), "check-config", file.string()});
  const auto code = lvt.Wait(60s);
  return {code.value_or(-1), lvt.output()};
}

// The shipped lab, copied so that it can be changed: its DDS profile path made absolute.
std::string ShippedLab(const std::string& name) {
  std::ifstream in(SourceDir() / "deploy" / "labs" / name);
  std::stringstream text;
  text << in.rdbuf();
  std::string lab = text.str();
  const std::string relative = "\"../cyclonedds/loopback.xml\"";
  const auto at = lab.find(relative);
  if (at != std::string::npos) {
    lab.replace(at,
                relative.size(),
                "\"" + (SourceDir() / "deploy" / "cyclonedds" / "loopback.xml").string() + "\"");
  }
  return lab;
}

// 1-based line of the first occurrence of `text`.
int LineOf(const std::string& lab, const std::string& text) {
  const auto at = lab.find(text);
  return at == std::string::npos
             ? 0
             : 1 + static_cast<int>(std::count(
                       lab.begin(), lab.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
}

TEST(CheckConfig, ShippedLabsPass) {
  for (const char* name : {"virtual-lab-2.toml", "virtual-lab-4.toml"}) {
    const CheckRun run = CheckConfig(SourceDir() / "deploy" / "labs" / name);
    EXPECT_EQ(run.code, 0) << name << ":\n" << run.output;
    EXPECT_NE(run.output.find(": ok ("), std::string::npos) << run.output;
  }
}

TEST(CheckConfig, AMisspeltKeyInAnySectionIsRefusedWithItsLine) {
  struct Case {
    const char* after;    // the line the misspelt key is added after
    const char* key;      // the misspelt key
    const char* section;  // key path of its section
  };
  const Case cases[] = {
      {"[services.labsim]", "realtme = true", "services.labsim.realtme"},
      {"[services.camera_gateway]", "min_intensty = 2", "services.camera_gateway.min_intensty"},
      {"[services.mirror_controller]", "dead_band = 0.001", "services.mirror_controller.dead_band"},
      {"[services.tracker]", "max_skew_normalised = 0.01", "services.tracker.max_skew_normalised"},
      {"[sim]", "sed = 3", "sim.sed"},
  };
  ScratchDir dir("check-config");
  for (const Case& c : cases) {
    std::string lab = ShippedLab("virtual-lab-2.toml");
    const auto at = lab.find(std::string("\n") + c.after + "\n");
    ASSERT_NE(at, std::string::npos) << c.after;
    lab.insert(at + 2 + std::string(c.after).size(), std::string(c.key) + "\n");
    const std::filesystem::path file = dir.path() / "lab.toml";
    std::ofstream(file) << lab;
    const CheckRun run = CheckConfig(file);
    EXPECT_EQ(run.code, 78) << c.key << ":\n" << run.output;
    const std::string expected = file.string() + ": " + c.section + ": unknown key";
    EXPECT_NE(run.output.find(expected), std::string::npos) << expected << "\n" << run.output;
    const std::string line = "(line " + std::to_string(LineOf(lab, c.key)) + ")";
    EXPECT_NE(run.output.find(line), std::string::npos) << line << "\n" << run.output;
  }
}

}  // namespace
