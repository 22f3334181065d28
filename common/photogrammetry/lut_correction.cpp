#include "photogrammetry/lut_correction.h"

#include <cassert>
#include <cmath>

namespace lvt::photogrammetry {
namespace {

constexpr int kN = InternalCorrectionTable::kNodesPerAxis;

// Locates the grid square of one coordinate; false in the border outside the grid. The
// last node (4073 SU) closes the last square, so a point exactly on it belongs to square 49.
bool SquareOf(double raw_su, int* square, double* offset_su) {
  const double t =
      (raw_su - InternalCorrectionTable::kBorderSu) / InternalCorrectionTable::kSquareSu;
  if (t < 0.0 || t > kN - 1) return false;
  int i = static_cast<int>(t);
  if (i == kN - 1) i = kN - 2;
  *square = i;
  *offset_su = raw_su - InternalCorrectionTable::NodePositionSu(i);
  return true;
}

CorrectionStatus CheckRaw(const Eigen::Vector2d& raw_su) {
  if (!raw_su.allFinite()) return CorrectionStatus::kNotFinite;
  if (!IsValidRawSu(raw_su)) return CorrectionStatus::kOutsideSensor;
  return CorrectionStatus::kOk;
}

}  // namespace

std::string_view ToString(CorrectionStatus status) {
  switch (status) {
    case CorrectionStatus::kOk:
      return "ok";
    case CorrectionStatus::kNotFinite:
      return "not finite";
    case CorrectionStatus::kOutsideSensor:
      return "outside 0..4095 SU";
    case CorrectionStatus::kOutsideGrid:
      return "outside the correction grid";
    case CorrectionStatus::kInvalidRegion:
      return "in an invalid region of the correction table";
  }
  return "unknown";
}

InternalCorrectionTable::InternalCorrectionTable()
    : correction_su_(kN * kN, Eigen::Vector2d::Zero()), valid_(kN * kN, 1) {
  for (int iv = 0; iv < kN; ++iv) {
    for (int iu = 0; iu < kN; ++iu) {
      const bool outer = iu < kInvalidOuterRings || iv < kInvalidOuterRings ||
                         iu >= kN - kInvalidOuterRings || iv >= kN - kInvalidOuterRings;
      valid_[Index(iu, iv)] = outer ? 0 : 1;
    }
  }
}

void InternalCorrectionTable::SetNode(int iu,
                                      int iv,
                                      const Eigen::Vector2d& correction_su,
                                      bool valid) {
  assert(iu >= 0 && iu < kN && iv >= 0 && iv < kN);
  // A non-finite correction can never be applied, whatever the caller claims.
  const bool usable = valid && correction_su.allFinite();
  valid_[Index(iu, iv)] = usable ? 1 : 0;
  // An invalid node keeps no value: on the edge of the usable field it still enters the
  // interpolation with weight zero, and 0 x NaN (or 0 x inf) would reach the result.
  correction_su_[Index(iu, iv)] = usable ? correction_su : Eigen::Vector2d::Zero();
}

Eigen::Vector2d InternalCorrectionTable::NodeCorrection(int iu, int iv) const {
  assert(iu >= 0 && iu < kN && iv >= 0 && iv < kN);
  return correction_su_[Index(iu, iv)];
}

bool InternalCorrectionTable::NodeValid(int iu, int iv) const {
  assert(iu >= 0 && iu < kN && iv >= 0 && iv < kN);
  return valid_[Index(iu, iv)] != 0;
}

CorrectionResult InternalCorrectionTable::Correct(const Eigen::Vector2d& raw_su) const {
  CorrectionResult out;
  out.status = CheckRaw(raw_su);
  if (out.status != CorrectionStatus::kOk) return out;
  int iu, iv;
  double du_off, dv_off;
  if (!SquareOf(raw_su.x(), &iu, &du_off) || !SquareOf(raw_su.y(), &iv, &dv_off)) {
    out.status = CorrectionStatus::kOutsideGrid;
    return out;
  }
  // Node numbering of the shape functions: 1 = (+r,+s), 2 = (-r,+s), 3 = (-r,-s), 4 = (+r,-s).
  const int n1 = Index(iu + 1, iv + 1);
  const int n2 = Index(iu, iv + 1);
  const int n3 = Index(iu, iv);
  const int n4 = Index(iu + 1, iv);
  const double r = 2.0 * du_off / kSquareSu - 1.0;
  const double s = 2.0 * dv_off / kSquareSu - 1.0;
  const double h1 = 0.25 * (1 + r) * (1 + s);
  const double h2 = 0.25 * (1 - r) * (1 + s);
  const double h3 = 0.25 * (1 - r) * (1 - s);
  const double h4 = 0.25 * (1 + r) * (1 - s);
  // Only nodes that carry weight matter: a point exactly on the edge of the usable field
  // (on a valid node line) is still corrected, with the invalid neighbours weighted zero.
  if ((h1 > 0 && !valid_[n1]) || (h2 > 0 && !valid_[n2]) || (h3 > 0 && !valid_[n3]) ||
      (h4 > 0 && !valid_[n4])) {
    out.status = CorrectionStatus::kInvalidRegion;
    return out;
  }
  out.correction_su = h1 * correction_su_[n1] + h2 * correction_su_[n2] + h3 * correction_su_[n3] +
                      h4 * correction_su_[n4];
  out.status = CorrectionStatus::kOk;
  return out;
}

DenseCorrectionTable::DenseCorrectionTable(const InternalCorrectionTable& table)
    : squares_(kSquares * kSquares) {
  const double inv_l = 1.0 / InternalCorrectionTable::kSquareSu;
  for (int iv = 0; iv < kSquares; ++iv) {
    for (int iu = 0; iu < kSquares; ++iu) {
      // With x, y the offsets in the square, bilinear interpolation of corner values
      // c00 (lower-left), c10, c01, c11 is c00 + (c10-c00) x/L + (c01-c00) y/L
      // + (c11-c10-c01+c00) x y / L^2, the same polynomial as the h1..h4 sum.
      const Eigen::Vector2d c00 = table.NodeCorrection(iu, iv);
      const Eigen::Vector2d c10 = table.NodeCorrection(iu + 1, iv);
      const Eigen::Vector2d c01 = table.NodeCorrection(iu, iv + 1);
      const Eigen::Vector2d c11 = table.NodeCorrection(iu + 1, iv + 1);
      Square& sq = squares_[iv * kSquares + iu];
      for (int k = 0; k < 2; ++k) {
        std::array<double, 4>& c = (k == 0) ? sq.du : sq.dv;
        c[0] = c00[k];
        c[1] = (c10[k] - c00[k]) * inv_l;
        c[2] = (c01[k] - c00[k]) * inv_l;
        c[3] = (c11[k] - c10[k] - c01[k] + c00[k]) * inv_l * inv_l;
      }
      sq.valid00 = table.NodeValid(iu, iv);
      sq.valid10 = table.NodeValid(iu + 1, iv);
      sq.valid01 = table.NodeValid(iu, iv + 1);
      sq.valid11 = table.NodeValid(iu + 1, iv + 1);
      sq.valid = sq.valid00 && sq.valid10 && sq.valid01 && sq.valid11;
    }
  }
}

// The rare point on a square's edge: only corners with non-zero weight must be valid, as in
// InternalCorrectionTable::Correct.
bool DenseCorrectionTable::EdgeValid(const Square& sq, double x, double y) {
  const double l = InternalCorrectionTable::kSquareSu;
  const bool need_x0 = x < l;
  const bool need_x1 = x > 0.0;
  const bool need_y0 = y < l;
  const bool need_y1 = y > 0.0;
  return (!(need_x0 && need_y0) || sq.valid00) && (!(need_x1 && need_y0) || sq.valid10) &&
         (!(need_x0 && need_y1) || sq.valid01) && (!(need_x1 && need_y1) || sq.valid11);
}

CorrectionResult DenseCorrectionTable::Correct(const Eigen::Vector2d& raw_su) const {
  CorrectionResult out;
  out.status = CheckRaw(raw_su);
  if (out.status != CorrectionStatus::kOk) return out;
  int iu, iv;
  double x, y;
  if (!SquareOf(raw_su.x(), &iu, &x) || !SquareOf(raw_su.y(), &iv, &y)) {
    out.status = CorrectionStatus::kOutsideGrid;
    return out;
  }
  const Square& sq = squares_[iv * kSquares + iu];
  if (!sq.valid && !EdgeValid(sq, x, y)) {
    out.status = CorrectionStatus::kInvalidRegion;
    return out;
  }
  out.correction_su.x() = sq.du[0] + sq.du[1] * x + (sq.du[2] + sq.du[3] * x) * y;
  out.correction_su.y() = sq.dv[0] + sq.dv[1] * x + (sq.dv[2] + sq.dv[3] * x) * y;
  out.status = CorrectionStatus::kOk;
  return out;
}

NormalizedResult NormalizedFromRaw(const CameraIntrinsics& intrinsics,
                                   const InternalCorrectionTable& table,
                                   const Eigen::Vector2d& raw_su) {
  NormalizedResult out;
  const CorrectionResult c = table.Correct(raw_su);
  out.status = c.status;
  if (!c.usable()) return out;
  out.normalized = NormalizedFromRaw(intrinsics, raw_su, c.correction_su);
  return out;
}

RawResult RawFromCorrected(const CameraIntrinsics& intrinsics,
                           const InternalCorrectionTable& table,
                           const Eigen::Vector2d& corrected_su) {
  RawResult out;
  if (!corrected_su.allFinite()) return out;
  const Eigen::Vector2d target = corrected_su + intrinsics.principal_point_su;  // u + du
  Eigen::Vector2d raw = target;
  for (int k = 0; k < 50; ++k) {
    const CorrectionResult c = table.Correct(raw);
    if (!c.usable()) {
      out.status = c.status;
      return out;
    }
    const Eigen::Vector2d next = target - c.correction_su;
    const double step = (next - raw).cwiseAbs().maxCoeff();
    raw = next;
    if (step < 1e-9) {
      const CorrectionResult last = table.Correct(raw);
      out.status = last.status;
      out.raw_su = raw;
      return out;
    }
  }
  out.status = CorrectionStatus::kInvalidRegion;  // did not converge: table too steep here
  out.raw_su = raw;
  return out;
}

}  // namespace lvt::photogrammetry
