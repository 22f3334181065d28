// OpenCV's camera model as lvt reads it (photogrammetry/opencv_lens.h): the pose convention,
// the distortion, and its inverse. Where OpenCV is installed (optional, as for the benchmarks)
// cv::projectPoints is the independent reference; everywhere, the inverse is checked against
// the forward model and a known rotation.
#include "photogrammetry/opencv_lens.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#ifdef LVT_HAVE_OPENCV
#include <opencv2/calib3d.hpp>
#endif

namespace lvt::photogrammetry {
namespace {

// A wide-angle lens of the kind cv::calibrateCamera reports for a 1920x1080 sensor.
OpenCvLens WideLens() {
  OpenCvLens lens;
  lens.fx = 1400.0;
  lens.fy = 1390.0;
  lens.cx = 962.5;
  lens.cy = 541.0;
  lens.k1 = -0.31;
  lens.k2 = 0.12;
  lens.p1 = 8e-4;
  lens.p2 = -5e-4;
  lens.k3 = -0.02;
  return lens;
}

TEST(OpenCvLens, UndistortInvertsDistortOverTheField) {
  const OpenCvLens lens = WideLens();
  std::mt19937_64 rng(42);
  // The field of the 1920x1080 image: |x'| < 0.69, |y'| < 0.39 in normalised units.
  std::uniform_real_distribution<double> x(-0.69, 0.69), y(-0.39, 0.39);
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector2d n(x(rng), y(rng));
    const std::optional<Eigen::Vector2d> back = lens.Undistort(lens.Distort(n));
    ASSERT_TRUE(back.has_value()) << n.transpose();
    worst = std::max(worst, (*back - n).norm());
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(OpenCvLens, JacobianIsTheDerivativeOfDistort) {
  const OpenCvLens lens = WideLens();
  for (const Eigen::Vector2d& n :
       {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.6, -0.35), Eigen::Vector2d(-0.3, 0.2)}) {
    Eigen::Matrix2d numeric;
    const double h = 1e-6;
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector2d step = h * Eigen::Vector2d::Unit(k);
      numeric.col(k) = (lens.Distort(n + step) - lens.Distort(n - step)) / (2 * h);
    }
    EXPECT_LT((lens.Jacobian(n) - numeric).norm(), 1e-5 * numeric.norm()) << n.transpose();
  }
  EXPECT_NEAR(
      lens.PixelsPerNormalizedAt(Eigen::Vector2d::Zero()), lens.PixelsPerNormalized(), 1e-9);
}

TEST(OpenCvLens, PoseIsRotationAndCentreOfTheExtrinsics) {
  // r = (0, 0, pi/2): R turns x into y. X_cam = R X + t is zero at the centre -R^T t.
  const Eigen::Vector3d t(0.5, -1.0, 3.0);
  const CameraPose pose = PoseFromOpenCv(Eigen::Vector3d(0.0, 0.0, std::numbers::pi / 2), t);
  EXPECT_LT((pose.M * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  EXPECT_LT((pose.M * pose.x_oc + t).norm(), 1e-15);
}

#ifdef LVT_HAVE_OPENCV
TEST(OpenCvLens, ProjectionEqualsOpenCvProjectPoints) {
  const OpenCvLens lens = WideLens();
  const cv::Mat k = (cv::Mat_<double>(3, 3) << lens.fx, 0, lens.cx, 0, lens.fy, lens.cy, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << lens.k1, lens.k2, lens.p1, lens.p2, lens.k3);
  const cv::Vec3d rvec(0.3, -1.1, 0.4), tvec(0.2, 0.1, 4.0);
  const CameraPose pose = PoseFromOpenCv(Eigen::Vector3d(rvec[0], rvec[1], rvec[2]),
                                         Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> box(-1.0, 1.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 2000; ++i) points.emplace_back(box(rng), box(rng), box(rng));
  std::vector<cv::Point2d> pixels;
  cv::projectPoints(points, rvec, tvec, k, dist, pixels);
  double worst_projection = 0.0, worst_undistort = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d x(points[i].x, points[i].y, points[i].z);
    const Eigen::Vector2d normalized = ProjectNormalized(pose, x);
    const Eigen::Vector2d pixel(pixels[i].x, pixels[i].y);
    worst_projection = std::max(worst_projection, (lens.Distort(normalized) - pixel).norm());
    const std::optional<Eigen::Vector2d> back = lens.Undistort(pixel);
    ASSERT_TRUE(back.has_value());
    worst_undistort = std::max(worst_undistort, (*back - normalized).norm());
  }
  EXPECT_LT(worst_projection, 1e-9);  // pixels
  EXPECT_LT(worst_undistort, 1e-11);  // normalised
}
#endif

}  // namespace
}  // namespace lvt::photogrammetry
