// `lvt verify`'s figures (docs/calibrator.md, "Verification"): each position's structure pose
// from the live tracker against the virtual lab's truth, the same for the true calibration,
// the summary JSON and the floor maps of thesis figures 6.6-6.11 as SVG.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace lvt::cli {

// One structure position, errors in the global (virtual lab) axes: x along the 7.3 m area,
// y across it, z up; orientation errors as the small rotation (rad) about each axis that takes
// the true orientation to the measured one (alpha, beta, gamma of figures 6.9-6.11).
struct PositionScore {
  int placement = 0;                                  // rig placement index
  Eigen::Vector2d floor_m = Eigen::Vector2d::Zero();  // where it stood (truth), for the maps
  bool valid = false;  // the tracker gave a valid pose for most frames
  std::string why_invalid;
  int poses_valid = 0, poses_invalid = 0;
  Eigen::Vector3d position_error_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d orientation_error_rad = Eigen::Vector3d::Zero();
  bool true_valid = false;  // the true calibration's tracker had poses in the window
  Eigen::Vector3d true_position_error_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d true_orientation_error_rad = Eigen::Vector3d::Zero();
};

struct VerifyFacts {
  std::string lab, plan, calibration;
  int frames_per_position = 0;
  std::uint64_t seed = 0;
  double duration_s = 0.0;
  std::vector<Eigen::Vector2d> units_m;  // the units' places on the floor, for the maps
};

nlohmann::json VerifyReport(const VerifyFacts& facts, const std::vector<PositionScore>& positions);

// map-x-mm.svg ... map-gamma-deg.svg in `dir`; the files written.
std::vector<std::filesystem::path> WriteVerifyMaps(const VerifyFacts& facts,
                                                   const std::vector<PositionScore>& positions,
                                                   const std::filesystem::path& dir);

}  // namespace lvt::cli
