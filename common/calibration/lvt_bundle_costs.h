// The cost functions of the LVT bundle adjustment (lvt_bundle.cpp, the only translation unit
// that includes this header: auto-diff is costly to compile).
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <cmath>
#include <utility>
#include <vector>

namespace lvt::calibration::internal::bundle {

template <typename T>
void MulConst(const Eigen::Matrix3d& m, const T* v, T* out) {
  for (int r = 0; r < 3; ++r) out[r] = T(m(r, 0)) * v[0] + T(m(r, 1)) * v[1] + T(m(r, 2)) * v[2];
}
template <typename T>
void MulConstTransposed(const Eigen::Matrix3d& m, const T* v, T* out) {
  for (int r = 0; r < 3; ++r) out[r] = T(m(0, r)) * v[0] + T(m(1, r)) * v[1] + T(m(2, r)) * v[2];
}

// Basis rotations of 5.17 and 5.18 and their transposes applied to a vector.
template <typename T>
void ApplyTilt(const T& c, const T& s, bool transposed, const T* v, T* out) {
  const T sg = transposed ? -s : s;
  out[0] = v[0];
  out[1] = c * v[1] + sg * v[2];
  out[2] = -sg * v[1] + c * v[2];
}
template <typename T>
void ApplyTurn(const T& c, const T& s, bool transposed, const T* v, T* out) {
  const T st = transposed ? -s : s;
  out[0] = c * v[0] - st * v[2];
  out[1] = v[1];
  out[2] = st * v[0] + c * v[2];
}

// Image residual (SU) of one marker observation, eq. 5.20 with the unit's parameters:
//   theta = encoder model (mirror_model.h) + the error of this encoder reading,
//   x_c = M_cm^-1 M_Theta^-1 R M_Theta M_om (x_o - x_om) + x_cm,  x_o = R_p x_s + t_p,
//   x_s = c + Rot(a, table angle) (m - c)  (marker m about the table axis a through c).
// Rotations are left perturbations of the start so that they stay well away from the
// rotation-vector singularity at pi (M_cm is a rotation by ~pi, 6.2.1). The table axis block
// is (tilt about x_s, tilt about z_s, c_x, c_z): a tilted y axis through a point of the
// y = 0 plane, which is every axis the table can have that is not horizontal.
struct LvtResidual {
  LvtResidual(const Eigen::Matrix3d& r_p0_in,
              double table_angle_in,
              const Eigen::Matrix3d& m_cm0_in,
              const Eigen::Matrix3d& m_om0_in,
              double encoder_in,
              int cycles_in,
              const Eigen::Vector2d& uv_in,
              double d_su_in)
      : r_p0(r_p0_in),
        table_angle(table_angle_in),
        m_cm0(m_cm0_in),
        m_om0(m_om0_in),
        encoder(encoder_in),
        cycles(cycles_in),
        uv(uv_in),
        d_su(d_su_in) {}

  template <typename T>
  bool operator()(const T* w_cm,
                  const T* x_cm,
                  const T* w_om,
                  const T* x_om,
                  const T* gamma,
                  const T* harmonic,
                  const T* reading_error,
                  const T* w_p,
                  const T* t_p,
                  const T* marker,
                  const T* axis,
                  T* residual) const {
    // Marker about the table axis, in the structure frame at table step 0.
    const T tilt[3] = {axis[0], T(0.0), axis[1]};
    const T y[3] = {T(0.0), T(1.0), T(0.0)};
    T a[3];
    ceres::AngleAxisRotatePoint(tilt, y, a);
    const T c[3] = {axis[2], T(0.0), axis[3]};
    const T turn[3] = {T(table_angle) * a[0], T(table_angle) * a[1], T(table_angle) * a[2]};
    const T rel[3] = {marker[0] - c[0], marker[1] - c[1], marker[2] - c[2]};
    T xs[3];
    ceres::AngleAxisRotatePoint(turn, rel, xs);
    for (int i = 0; i < 3; ++i) xs[i] += c[i];
    T rxs[3];
    MulConst(r_p0, xs, rxs);
    T xg[3];
    ceres::AngleAxisRotatePoint(w_p, rxs, xg);
    T d[3];
    for (int i = 0; i < 3; ++i) d[i] = xg[i] + t_p[i] - x_om[i];
    T m0d[3];
    MulConst(m_om0, d, m0d);
    T xm[3];
    ceres::AngleAxisRotatePoint(w_om, m0d, xm);  // reference mirror coordinates
    const double k_enc = cycles * encoder;
    // The encoder model (mirror_model.h) plus this reading's own error (zero and held constant
    // for a unit whose readings are taken as exact).
    const T theta = T(encoder) + harmonic[0] * std::cos(k_enc) + harmonic[1] * std::sin(k_enc) +
                    reading_error[0];
    const T cg = cos(gamma[0]);
    const T sg = sin(gamma[0]);
    const T ct = cos(theta);
    const T st = sin(theta);
    // M_Theta = M_gamma M_theta M_gamma^T, then R, then M_Theta^T = M_gamma M_theta^T M_gamma^T.
    T p[3], q[3], r[3];
    ApplyTilt(cg, sg, true, xm, p);
    ApplyTurn(ct, st, false, p, q);
    ApplyTilt(cg, sg, false, q, r);
    r[2] = -r[2];
    ApplyTilt(cg, sg, true, r, p);
    ApplyTurn(ct, st, true, p, q);
    ApplyTilt(cg, sg, false, q, r);
    // M_cm^-1 = M_cm0^T Rot(-w_cm).
    const T minus_w[3] = {-w_cm[0], -w_cm[1], -w_cm[2]};
    T rc[3];
    ceres::AngleAxisRotatePoint(minus_w, r, rc);
    T xc[3];
    MulConstTransposed(m_cm0, rc, xc);
    for (int i = 0; i < 3; ++i) xc[i] += x_cm[i];
    residual[0] = T(d_su) * (xc[0] / xc[2] - T(uv.x()));
    residual[1] = T(d_su) * (xc[1] / xc[2] - T(uv.y()));
    return true;
  }

  Eigen::Matrix3d r_p0;
  double table_angle;
  Eigen::Matrix3d m_cm0;
  Eigen::Matrix3d m_om0;
  double encoder;
  int cycles;
  Eigen::Vector2d uv;
  double d_su;
};

// The gauge of the refined structure (lvt_calibration.h): w C^T (m - m_nominal) = 0 with C
// the 7 similarity motions of the nominal markers. The camera data are exactly invariant
// under those motions (a similarity of the whole world leaves every image unchanged), so the
// minimum satisfies the constraint exactly whatever the weight; the weight only has to be
// large enough that the constraint's share of the covariance, ~1/w^2 along the gauge, is
// negligible, and small enough that the data's information on the markers stays visible to
// the rank check (w = 1e5 per metre: 1 SU per 10 micrometres).
class StructureGaugeCost : public ceres::CostFunction {
 public:
  StructureGaugeCost(const Eigen::MatrixXd& c,
                     const std::vector<Eigen::Vector3d>& nominal,
                     double w)
      : c_(c), nominal_(nominal), w_(w) {
    set_num_residuals(static_cast<int>(c.cols()));
    for (size_t i = 0; i < nominal.size(); ++i) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const int k = static_cast<int>(c_.cols());
    Eigen::Map<Eigen::VectorXd> r(residuals, k);
    r.setZero();
    for (size_t i = 0; i < nominal_.size(); ++i) {
      const Eigen::Vector3d dm = Eigen::Map<const Eigen::Vector3d>(parameters[i]) - nominal_[i];
      r += w_ * c_.middleRows<3>(3 * static_cast<int>(i)).transpose() * dm;
      if (jacobians != nullptr && jacobians[i] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> j(jacobians[i], k, 3);
        j = w_ * c_.middleRows<3>(3 * static_cast<int>(i)).transpose();
      }
    }
    return true;
  }

 private:
  Eigen::MatrixXd c_;
  std::vector<Eigen::Vector3d> nominal_;
  double w_;
};

// The scale from measured distances: w (sum of |m_a - m_b| - sum of the measured distances),
// with the exact distances of the current markers. (A constraint linearised once at the
// nominal geometry misses by the second-order term, change^2 / distance per distance: with the
// 3 mm of an as-built structure, 0.1-0.2 mm in the sum.) The camera data are invariant under
// a scaling of the whole world about the markers' centroid, which also keeps the six rigid
// gauge rows satisfied, so the minimum meets this row exactly whatever w; only the
// covariance weighs it, by the measurements' error.
class DistanceSumCost : public ceres::CostFunction {
 public:
  // `pairs` index the parameter blocks (distinct markers), one block per marker.
  DistanceSumCost(std::vector<std::pair<int, int>> pairs, int num_blocks, double target_m, double w)
      : pairs_(std::move(pairs)), num_blocks_(num_blocks), target_m_(target_m), w_(w) {
    set_num_residuals(1);
    for (int i = 0; i < num_blocks; ++i) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    if (jacobians != nullptr) {
      for (int i = 0; i < num_blocks_; ++i) {
        if (jacobians[i] != nullptr) Eigen::Map<Eigen::RowVector3d>(jacobians[i]).setZero();
      }
    }
    double sum = 0.0;
    for (const auto& [a, b] : pairs_) {
      const Eigen::Vector3d ab = Eigen::Map<const Eigen::Vector3d>(parameters[b]) -
                                 Eigen::Map<const Eigen::Vector3d>(parameters[a]);
      const double d = ab.norm();
      sum += d;
      if (jacobians == nullptr || !(d > 0.0)) continue;
      const Eigen::RowVector3d u = ab.transpose() / d;
      if (jacobians[b] != nullptr) Eigen::Map<Eigen::RowVector3d>(jacobians[b]) += w_ * u;
      if (jacobians[a] != nullptr) Eigen::Map<Eigen::RowVector3d>(jacobians[a]) -= w_ * u;
    }
    residuals[0] = w_ * (sum - target_m_);
    return true;
  }

 private:
  std::vector<std::pair<int, int>> pairs_;
  int num_blocks_;
  double target_m_;
  double w_;
};

// The error of one encoder reading as an observation of zero with the reading's standard
// deviation, weighted against the image residuals: w = sigma_image / sigma_reading (SU per rad).
class ReadingErrorPrior : public ceres::SizedCostFunction<1, 1> {
 public:
  explicit ReadingErrorPrior(double w) : w_(w) {}
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    residuals[0] = w_ * parameters[0][0];
    if (jacobians != nullptr && jacobians[0] != nullptr) jacobians[0][0] = w_;
    return true;
  }

 private:
  double w_;
};

}  // namespace lvt::calibration::internal::bundle
