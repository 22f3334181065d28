// `lvt calib`: what its translation units share. cmd_calib.cpp registers the command and holds
// resect, dlt and internal; cmd_calib_lvt.cpp holds `lvt calib lvt`, the largest of them.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "photogrammetry/camera_model.h"

namespace lvt::cli::calib {

// `j` indented by 2 with a final newline; throws std::runtime_error naming `path` when the
// file cannot be written.
void WriteJson(const std::string& path, const nlohmann::json& j);

// u_p, v_p of a SELSPOT unit: on the 12-bit detector (4.2.1 holds it at the centre, 2048).
CLI::Validator PixelOnDetector();

// The options of `lvt calib lvt`.
struct LvtArgs {
  std::string input;
  std::string output_dir = ".";
  std::vector<std::string> internal;
  // Apply the internal files' intensity tables (3.3.1). Off by default: the camera gateway
  // does not apply them yet, and a calibration must see the images the live system sees.
  bool intensity_correction = false;
  double principal_distance_su = 0.0;
  std::vector<double> principal_point_su = {lvt::photogrammetry::kSelspotCentreSu,
                                            lvt::photogrammetry::kSelspotCentreSu};
  int reference_placement = 0;
  double image_sigma_su = 0.0;
  std::string harmonic = "auto";
  bool no_refine_structure = false;
  int harmonic_cycles = 1;
  std::vector<std::string> structure_distances;  // "A,B,D": marker ids A, B, distance D in m
};

// Adds the subcommand `lvt` to `calib`, reading its options into `args` (which must outlive
// the parse).
CLI::App* AddLvtCommand(CLI::App& calib, LvtArgs& args);
// Runs `lvt calib lvt`; the process exit code (0, or 2 with the reason on stderr).
int RunLvt(const LvtArgs& args);

}  // namespace lvt::cli::calib
