// The reflection model (photogrammetry/reflections.h) on hand-made geometry: Fresnel values
// computed by hand, a floor image where the mirror image projects, every reason a reflection
// is not seen, the bias of the centroid formula, and a point whose rays were built by the
// forward model triangulated back to the truth.
#include "photogrammetry/reflections.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace lvt::photogrammetry {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A camera at `centre` looking along +y (z_c = global y), x_c = global x, y_c = -global z.
CameraPose LookingAlongY(const Eigen::Vector3d& centre) {
  CameraPose pose;
  pose.M << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  pose.x_oc = centre;
  return pose;
}

Surface Floor(double gloss = 1.0, double n = 1.5) {
  return {"floor",
          Eigen::Vector3d(0, 5, 0),
          Eigen::Vector3d::UnitZ(),
          Eigen::Vector3d::UnitY(),
          20.0,
          20.0,
          gloss,
          n};
}

TEST(Reflections, FresnelHandValues) {
  EXPECT_NEAR(FresnelReflectance(1.0, 1.5), 0.04, 1e-12);  // ((n - 1) / (n + 1))^2
  // 80 deg: R_s 0.53860, R_p 0.23682 by hand (sin t' = 0.65654, cos t' = 0.75429).
  EXPECT_NEAR(FresnelReflectance(std::cos(80 * kDeg), 1.5), 0.38771, 2e-5);
  // Brewster's angle atan(n): R_p = 0, so the mean is R_s / 2; R_s = cos^2(2 theta_B) there.
  const double brewster = std::atan(1.5);
  const double r_s = std::pow(std::cos(2.0 * brewster), 2.0);
  EXPECT_NEAR(FresnelReflectance(std::cos(brewster), 1.5), 0.5 * r_s, 1e-12);
  EXPECT_NEAR(FresnelReflectance(0.0, 1.5), 1.0, 1e-12);  // grazing
  Surface panel = Floor(0.3, 0.0);
  EXPECT_EQ(SurfaceReflectance(panel, 0.2), 0.3);  // constant without an index
}

TEST(Reflections, FloorImageWhereTheMirrorImageProjects) {
  ReflectionModel model;
  model.reflectors.push_back(Floor());
  const CameraPose camera = LookingAlongY({0, 0, 0.3});
  const Eigen::Vector3d marker(0.2, 8.0, 0.1);
  const CentroidBias b = PredictCentroidBias(model, camera, marker);
  ASSERT_EQ(b.reflections.size(), 1u);
  const Eigen::Vector3d image(0.2, 8.0, -0.1);
  EXPECT_TRUE(b.reflections[0].image_normalized.isApprox(ProjectNormalized(camera, image), 1e-12));
  // q by hand: bounce where the line from the camera to the image crosses z = 0, incidence
  // from there to the marker, the path lengths' ratio and the guessed lobe cos^2(beta).
  const Eigen::Vector3d c = camera.x_oc;
  const double t = c.z() / (c.z() - image.z());
  const Eigen::Vector3d bounce = c + t * (image - c);
  const Eigen::Vector3d leaving = (bounce - marker).normalized();
  const double rho = FresnelReflectance(std::abs(leaving.z()), 1.5);
  const double ratio = (marker - c).norm() / (image - c).norm();
  const double cos_beta = leaving.dot((c - marker).normalized());
  const double q = rho * ratio * ratio * cos_beta * cos_beta;
  EXPECT_NEAR(b.reflections[0].relative_intensity, q, 1e-12);
  // The centroid of two spots, weights 1 and q.
  const Eigen::Vector2d direct = ProjectNormalized(camera, marker);
  const Eigen::Vector2d centroid = (direct + q * b.reflections[0].image_normalized) / (1.0 + q);
  EXPECT_TRUE((direct + b.shift_normalized).isApprox(centroid, 1e-12));
  EXPECT_NEAR(b.shift_std_normalized, 0.25 * b.shift_normalized.norm() / (1.0 + q), 1e-15);
  // A floor reflection pulls the image towards the floor: y_c = -z grows.
  EXPECT_GT(b.shift_normalized.y(), 0.0);
}

TEST(Reflections, NotSeenForEveryReason) {
  const CameraPose camera = LookingAlongY({0, 0, 0.3});
  const Eigen::Vector3d marker(0.2, 8.0, 0.1);
  const auto count = [&](const ReflectionModel& m,
                         const Eigen::Vector3d& x,
                         std::optional<Eigen::Vector3d> axis = std::nullopt) {
    return PredictCentroidBias(m, camera, x, axis).reflections.size();
  };
  ReflectionModel model;
  model.reflectors.push_back(Floor());
  ASSERT_EQ(count(model, marker), 1u);
  // A matt floor.
  ReflectionModel matt = model;
  matt.reflectors[0].reflectance = 0.0;
  EXPECT_EQ(count(matt, marker), 0u);
  // The bounce outside the surface's extent.
  ReflectionModel small = model;
  small.reflectors[0].half_height_m = 0.5;  // y within 4.5..5.5; the bounce is near y = 6
  EXPECT_EQ(count(small, marker), 0u);
  // A baffle across the reflected path, low in front of the camera.
  ReflectionModel baffled = model;
  baffled.baffles.push_back({"baffle",
                             Eigen::Vector3d(0, 5.5, 0.05),
                             -Eigen::Vector3d::UnitY(),
                             Eigen::Vector3d::UnitZ(),
                             2.0,
                             0.05,
                             0.0,
                             0.0});
  EXPECT_EQ(count(baffled, marker), 0u);
  // The image out of the field: a marker high above a low camera close by.
  EXPECT_EQ(count(model, Eigen::Vector3d(0.0, 1.5, 0.35)), 0u);
  // A marker below the surface's reflecting side (a panel seen from behind).
  ReflectionModel flipped = model;
  flipped.reflectors[0].normal = -Eigen::Vector3d::UnitZ();
  EXPECT_EQ(count(flipped, marker), 0u);
  // An LED whose axis points straight down sends nothing up the direct path: not seen.
  EXPECT_TRUE(
      PredictCentroidBias(model, camera, marker, Eigen::Vector3d(0, 0, 1)).reflections.empty());
  // An LED facing the camera but tilted up: the floor path leaves behind it.
  const Eigen::Vector3d up_tilted = Eigen::Vector3d(0, -1, 1).normalized();
  EXPECT_EQ(count(model, marker, up_tilted), 1u);  // the floor path is 6 deg below: still lit
  const Eigen::Vector3d steep = Eigen::Vector3d(0, -0.05, 1).normalized();
  EXPECT_EQ(count(model, marker, -steep), 0u);  // pointing down and away: direct unlit
}

// Rays built by the forward model (the centroid of the direct image and the floor image) are
// corrected back onto the marker; untouched rays stay as measured.
TEST(Reflections, CorrectedTriangulationRecoversTheMarker) {
  ReflectionModel model;
  model.reflectors.push_back(Floor(0.95));
  const Eigen::Vector3d marker(0.4, 7.0, 0.12);
  std::vector<RayObservation> rays;
  for (const double x : {-1.0, 1.0}) {
    const CameraPose camera = LookingAlongY({x, 0.0, 0.4});
    const CentroidBias b = PredictCentroidBias(model, camera, marker);
    ASSERT_EQ(b.reflections.size(), 1u);
    rays.push_back({camera,
                    ProjectNormalized(camera, marker) + b.shift_normalized,
                    1.0,
                    static_cast<int>(rays.size())});
  }
  const TriangulatedPoint plain = Triangulate(rays);
  ASSERT_TRUE(plain.usable());
  EXPECT_GT((plain.x_o - marker).norm(), 0.01) << "a floor image moves the point by cm";
  const ReflectionCorrectedPoint corrected = TriangulateCorrectingReflections(rays, model);
  ASSERT_TRUE(corrected.point.usable());
  EXPECT_TRUE(corrected.corrected);
  EXPECT_LT((corrected.point.x_o - marker).norm(), 1e-6) << corrected.iterations << " iterations";
  for (std::size_t i = 0; i < rays.size(); ++i) {
    EXPECT_GT(corrected.bias_sigmas[i], 10.0);
    EXPECT_GT(corrected.residual_bias_sigmas[i], 1.0);
  }
  // What the correction leaves is in the covariance: larger than the uncorrected point's.
  EXPECT_GT(corrected.point.covariance_per_image_variance.trace(),
            plain.covariance_per_image_variance.trace());
  // No reflector: nothing changes.
  const ReflectionCorrectedPoint none = TriangulateCorrectingReflections(rays, {});
  EXPECT_FALSE(none.corrected);
  EXPECT_TRUE(none.point.x_o.isApprox(plain.x_o, 1e-15));
}

}  // namespace
}  // namespace lvt::photogrammetry
