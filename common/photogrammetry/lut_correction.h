// Internal correction table of thesis section 4.2.1: a 51 x 51 grid of correction pairs
// (du, dv) over the SELSPOT field. Grid squares span 81 SU and a border of 23 SU lies
// outside the grid, so node i sits at 23 + 81 i SU (i = 0..50; the last node at 4073 SU).
// A raw point is corrected by the bilinear shape functions h1..h4 of its grid square:
//   h1 = (1+r)(1+s)/4, h2 = (1-r)(1+s)/4, h3 = (1-r)(1-s)/4, h4 = (1+r)(1-s)/4,
// with (r, s) in [-1, 1] the point's position in the square; du = sum h_i c_ri.
// The two outer rings of nodes are invalid (the thesis discarded them: no camera coordinates
// there or unacceptable error), and a point whose square touches an invalid node is
// rejected, not corrected. A calibration may mark more nodes invalid.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string_view>
#include <vector>

#include "photogrammetry/camera_model.h"

namespace lvt::photogrammetry {

enum class CorrectionStatus {
  kOk,
  kNotFinite,      // NaN or infinite coordinate
  kOutsideSensor,  // outside 0..4095 SU
  kOutsideGrid,    // in the 23 SU border outside the node grid
  kInvalidRegion,  // the grid square touches an invalid node (outer rings, bad calibration)
};
std::string_view ToString(CorrectionStatus status);

struct CorrectionResult {
  Eigen::Vector2d correction_su = Eigen::Vector2d::Zero();  // (du, dv) to add to (u, v)
  CorrectionStatus status = CorrectionStatus::kNotFinite;
  bool usable() const { return status == CorrectionStatus::kOk; }
};

class InternalCorrectionTable {
 public:
  static constexpr int kNodesPerAxis = 51;
  static constexpr double kSquareSu = 81.0;
  static constexpr double kBorderSu = 23.0;
  static constexpr int kInvalidOuterRings = 2;

  // Zero correction everywhere, outer two rings invalid: an ideal camera with the thesis'
  // usable field.
  InternalCorrectionTable();

  static double NodePositionSu(int index) { return kBorderSu + kSquareSu * index; }

  // Node (iu, iv): iu indexes u (columns), iv indexes v (rows). Preconditions: 0 <= i < 51.
  // An invalid node (valid false, or a non-finite correction) is stored as a zero correction:
  // its value is not kept, so NodeCorrection of an invalid node is zero.
  void SetNode(int iu, int iv, const Eigen::Vector2d& correction_su, bool valid = true);
  Eigen::Vector2d NodeCorrection(int iu, int iv) const;
  bool NodeValid(int iu, int iv) const;

  // Sections 4.2.1 shape-function interpolation.
  CorrectionResult Correct(const Eigen::Vector2d& raw_su) const;

 private:
  static int Index(int iu, int iv) { return iv * kNodesPerAxis + iu; }
  std::vector<Eigen::Vector2d> correction_su_;
  std::vector<unsigned char> valid_;
};

// The precomputed form the thesis weighs against per-point interpolation (it notes a full
// per-coordinate table would need 2 * 4096^2 entries). Here each of the 50 x 50 squares
// stores its bilinear polynomial du = c0 + c1 x + c2 y + c3 x y in local SU offsets (x, y)
// from the square's lower corner, plus one validity bit, so a point costs one lookup and
// three multiply-adds per axis instead of four node reads and four shape functions.
// It gives the same numbers as InternalCorrectionTable::Correct to rounding.
class DenseCorrectionTable {
 public:
  explicit DenseCorrectionTable(const InternalCorrectionTable& table);
  CorrectionResult Correct(const Eigen::Vector2d& raw_su) const;

 private:
  static constexpr int kSquares = InternalCorrectionTable::kNodesPerAxis - 1;
  struct Square {
    std::array<double, 4> du;  // c0..c3
    std::array<double, 4> dv;
    bool valid;  // all four corners
    bool valid00, valid10, valid01, valid11;
  };
  static bool EdgeValid(const Square& sq, double x, double y);
  std::vector<Square> squares_;
};

// Raw -> normalised with the table (section 2.1.3 chain). Fails with the table's status.
struct NormalizedResult {
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();
  CorrectionStatus status = CorrectionStatus::kNotFinite;
  bool usable() const { return status == CorrectionStatus::kOk; }
};
NormalizedResult NormalizedFromRaw(const CameraIntrinsics& intrinsics,
                                   const InternalCorrectionTable& table,
                                   const Eigen::Vector2d& raw_su);

// The raw reading that corrects to `corrected_su` (u + du(u) - u_p = ubar), by fixed-point
// iteration u <- ubar + u_p - du(u). It converges while the correction's gradient is below
// one, which holds for any sane table; used by simulators that start from truth. Fails
// (status not kOk) when the raw point would be outside the usable field.
struct RawResult {
  Eigen::Vector2d raw_su = Eigen::Vector2d::Zero();
  CorrectionStatus status = CorrectionStatus::kNotFinite;
  bool usable() const { return status == CorrectionStatus::kOk; }
};
RawResult RawFromCorrected(const CameraIntrinsics& intrinsics,
                           const InternalCorrectionTable& table,
                           const Eigen::Vector2d& corrected_su);

}  // namespace lvt::photogrammetry
