#include "observation.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lvt::calibrator {
namespace {

double Median(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  if (v.size() % 2 == 1) return v[mid];
  const double upper = v[mid];
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
}

// Half-width of the accepted band around the median: kOutlierSigmas robust sigmas.
double Band(const std::vector<double>& values, double median) {
  std::vector<double> deviation;
  deviation.reserve(values.size());
  for (double x : values) deviation.push_back(std::abs(x - median));
  return std::max(kOutlierFloorSu, kOutlierSigmas * 1.4826 * Median(deviation));
}

}  // namespace

AveragedMarker AverageRobustly(const std::vector<ImageSample>& samples) {
  AveragedMarker out;
  if (samples.empty()) return out;
  std::vector<double> u, v;
  for (const ImageSample& s : samples) {
    u.push_back(s.u_su);
    v.push_back(s.v_su);
  }
  const double mu = Median(u), mv = Median(v);
  const double bu = Band(u, mu), bv = Band(v, mv);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero(), sum_sq = Eigen::Vector2d::Zero();
  double intensity = 0.0;
  for (const ImageSample& s : samples) {
    if (std::abs(s.u_su - mu) > bu || std::abs(s.v_su - mv) > bv) {
      ++out.rejected;
      continue;
    }
    const Eigen::Vector2d p(s.u_su, s.v_su);
    sum += p;
    sum_sq += p.cwiseProduct(p);
    intensity += s.intensity;
    ++out.samples;
  }
  const double n = out.samples;
  out.mean_su = sum / n;
  out.intensity = intensity / n;
  if (out.samples > 1) {
    const Eigen::Vector2d var = (sum_sq - sum.cwiseProduct(sum) / n) / (n - 1.0);
    out.std_su = var.cwiseMax(0.0).cwiseSqrt();
  }
  return out;
}

std::map<int, AveragedMarker> ObservationAccumulator::Markers(int min_samples) const {
  std::map<int, AveragedMarker> out;
  for (const auto& [id, samples] : samples_) {
    AveragedMarker m = AverageRobustly(samples);
    if (m.samples >= min_samples) out[id] = m;
  }
  return out;
}

double ObservationAccumulator::MeanEncoderAngle() const {
  if (encoder_rad_.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  for (double a : encoder_rad_) sum += a;
  return sum / static_cast<double>(encoder_rad_.size());
}

double ObservationAccumulator::EncoderSpread() const {
  if (encoder_rad_.empty()) return 0.0;
  const auto [lo, hi] = std::minmax_element(encoder_rad_.begin(), encoder_rad_.end());
  return *hi - *lo;
}

void ObservationAccumulator::Clear() {
  samples_.clear();
  encoder_rad_.clear();
  frames_ = 0;
}

Eigen::Matrix3d MeanRotation(const std::vector<Eigen::Matrix3d>& rotations) {
  if (rotations.empty()) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& r : rotations) sum += r;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

double CentringStep(const Eigen::Vector2d& c,
                    const Eigen::Vector2d& dc_drad,
                    const Eigen::Vector2d& centre) {
  const double norm2 = dc_drad.squaredNorm();
  if (!(norm2 > 0.0)) return 0.0;
  return -dc_drad.dot(c - centre) / norm2;
}

}  // namespace lvt::calibrator
