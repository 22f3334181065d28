// Per-call cost of the photogrammetry core, with OpenCV doing the same work beside it when
// it was found at configure time (benchmark-only optional dependency). The same scenes are
// used for both, and each OpenCV benchmark reports its accuracy next to ours as counters
// (err_mm / err_deg), so speed and accuracy print in one run:
//   build/bin/bench_photogrammetry --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "geometry/rotation.h"
#include "photogrammetry/direct_pose.h"
#include "photogrammetry/lut_correction.h"
#include "photogrammetry/rigid_body.h"
#include "photogrammetry/robust_rigid_body.h"
#include "photogrammetry/triangulation.h"
#include "scene.h"

#ifdef LVT_HAVE_OPENCV
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#endif

namespace lvt::photogrammetry {
namespace {

using geometry::RigidTransform;
constexpr double kD = testing::kSelspotPrincipalDistanceSu;
constexpr double kNoise = 0.7 / kD;  // section 4.2.1 residual scatter, normalised
constexpr int kScenes = 256;

// ---- LUT ----
InternalCorrectionTable MakeTable() {
  InternalCorrectionTable t;
  for (int iv = 0; iv < 51; ++iv)
    for (int iu = 0; iu < 51; ++iu) {
      const double x = (InternalCorrectionTable::NodePositionSu(iu) - 2048) / 2048;
      const double y = (InternalCorrectionTable::NodePositionSu(iv) - 2048) / 2048;
      t.SetNode(iu, iv, {12 * x * (x * x + y * y), -9 * y * (x * x + y * y)}, t.NodeValid(iu, iv));
    }
  return t;
}

std::vector<Eigen::Vector2d> RawPoints() {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(200, 3900);
  std::vector<Eigen::Vector2d> p(4096);
  for (auto& x : p) x = {u(rng), u(rng)};
  return p;
}

void BM_LutCorrectShapeFunctions(benchmark::State& state) {
  const InternalCorrectionTable t = MakeTable();
  const auto pts = RawPoints();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(t.Correct(pts[i++ & 4095]));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LutCorrectShapeFunctions);

void BM_LutCorrectDense(benchmark::State& state) {
  const DenseCorrectionTable t(MakeTable());
  const auto pts = RawPoints();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(t.Correct(pts[i++ & 4095]));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LutCorrectDense);

// ---- Triangulation ----
struct PointScene {
  std::vector<RayObservation> rays;
  Eigen::Vector3d truth;
};

std::vector<PointScene> PointScenes(int n_cameras) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0.0, kNoise);
  std::vector<CameraPose> cams;
  for (int i = 0; i < n_cameras; ++i) {
    const double az = -0.785 + 1.57 * i / (n_cameras - 1);
    CameraPose c;
    const Eigen::Vector3d dir(std::sin(az), 0.1 * i, std::cos(az));
    c.x_oc = 2.5 * dir.normalized();
    const Eigen::Vector3d z = -c.x_oc.normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    c.M.row(0) = x;
    c.M.row(1) = z.cross(x);
    c.M.row(2) = z;
    cams.push_back(c);
  }
  std::vector<PointScene> scenes(kScenes);
  for (auto& s : scenes) {
    s.truth = testing::RandomInBox(rng, 0.4);
    for (int i = 0; i < n_cameras; ++i) {
      s.rays.push_back(
          {cams[i],
           ProjectNormalized(cams[i], s.truth) + Eigen::Vector2d(noise(rng), noise(rng)),
           1.0,
           i});
    }
  }
  return scenes;
}

void BM_Triangulate(benchmark::State& state) {
  const auto scenes = PointScenes(static_cast<int>(state.range(0)));
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Triangulate(scenes[i++ % kScenes].rays));
  }
  double err = 0;
  for (const auto& s : scenes) err += (Triangulate(s.rays).x_o - s.truth).norm();
  state.counters["err_mm"] = 1e3 * err / kScenes;
}
BENCHMARK(BM_Triangulate)->Arg(2)->Arg(4);

void BM_TriangulateTwoRayOnly(benchmark::State& state) {
  const auto scenes = PointScenes(2);
  size_t i = 0;
  for (auto _ : state) {
    const auto& s = scenes[i++ % kScenes];
    benchmark::DoNotOptimize(TriangulateTwoRay(s.rays[0], s.rays[1]));
  }
}
BENCHMARK(BM_TriangulateTwoRayOnly);

// ---- Rigid bodies ----
struct BodyScene {
  std::vector<Eigen::Vector3d> body, global;
  RigidTransform truth;
};

std::vector<BodyScene> BodyScenes(int n_markers) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 5e-4);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<BodyScene> scenes(kScenes);
  for (auto& s : scenes) {
    s.truth = {geometry::RotationFromVector(Eigen::Vector3d(n(rng), n(rng), n(rng))),
               testing::RandomInBox(rng, 1.0)};
    for (int m = 0; m < n_markers; ++m) {
      s.body.push_back(testing::RandomInBox(rng, 0.1));
      s.global.push_back(s.truth.Apply(s.body.back()) +
                         Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
  }
  return scenes;
}

template <RigidBodyResult (*Solve)(const std::vector<Eigen::Vector3d>&,
                                   const std::vector<Eigen::Vector3d>&,
                                   const RigidBodyOptions&)>
void BM_RigidBody(benchmark::State& state) {
  const auto scenes = BodyScenes(static_cast<int>(state.range(0)));
  const RigidBodyOptions options;
  size_t i = 0;
  for (auto _ : state) {
    const auto& s = scenes[i++ % kScenes];
    benchmark::DoNotOptimize(Solve(s.body, s.global, options));
  }
}
BENCHMARK(BM_RigidBody<SolveSchut>)->Name("BM_RigidBodySchut")->Arg(4)->Arg(12);
BENCHMARK(BM_RigidBody<SolveVeldpaus>)->Name("BM_RigidBodyVeldpaus")->Arg(4)->Arg(12);
BENCHMARK(BM_RigidBody<SolveKabsch>)->Name("BM_RigidBodyKabsch")->Arg(4)->Arg(12);

// The robust fit (robust_rigid_body.h) beside Kabsch: args (markers, outliers); an outlier is
// one marker moved 3 cm, which sends the fit through its minimal-set consensus.
void BM_RigidBodyRobust(benchmark::State& state) {
  auto scenes = BodyScenes(static_cast<int>(state.range(0)));
  for (auto& s : scenes) {
    for (int k = 0; k < state.range(1); ++k) s.global[static_cast<size_t>(k)].z() += 0.03;
  }
  const std::vector<Eigen::Matrix3d> covariance(static_cast<size_t>(state.range(0)),
                                                Eigen::Matrix3d::Identity() * 2.5e-7);
  size_t i = 0;
  for (auto _ : state) {
    const auto& s = scenes[i++ % kScenes];
    benchmark::DoNotOptimize(SolveRigidBodyRobust(s.body, s.global, covariance));
  }
}
BENCHMARK(BM_RigidBodyRobust)
    ->Args({4, 0})
    ->Args({4, 1})
    ->Args({12, 0})
    ->Args({12, 2})
    ->Args({16, 3});

// ---- Direct 6-DOF ----
// Pose of a 6-marker body in one camera (so OpenCV's single-view solvePnP does the same
// problem) and in two cameras (the tracker's case; OpenCV has no multi-view PnP).
struct PoseScene {
  std::vector<CameraPose> cams;
  std::vector<Eigen::Vector3d> body;
  std::vector<PoseObservation> obs;
  RigidTransform truth, previous;
};

std::vector<PoseScene> PoseScenes(int n_cameras) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0.0, kNoise);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<PoseScene> scenes(kScenes);
  for (auto& s : scenes) {
    for (int c = 0; c < n_cameras; ++c) {
      s.cams.push_back(testing::LookAtCamera(rng, Eigen::Vector3d::Zero(), 1.5));
    }
    s.truth = {geometry::RotationFromVector(0.5 * Eigen::Vector3d(n(rng), n(rng), n(rng))),
               testing::RandomInBox(rng, 0.05)};
    s.previous = {geometry::RotationFromVector(testing::RandomInBox(rng, 0.02)) * s.truth.rotation,
                  s.truth.translation + testing::RandomInBox(rng, 0.005)};
    for (int m = 0; m < 6; ++m) s.body.push_back(testing::RandomInBox(rng, 0.15));
    for (int c = 0; c < n_cameras; ++c)
      for (int m = 0; m < 6; ++m)
        s.obs.push_back({c,
                         m,
                         ProjectNormalized(s.cams[c], s.truth.Apply(s.body[m])) +
                             Eigen::Vector2d(noise(rng), noise(rng)),
                         1.0});
  }
  return scenes;
}

void BM_DirectPose(benchmark::State& state) {
  auto scenes = PoseScenes(static_cast<int>(state.range(0)));
  const bool warm = state.range(1) != 0;
  // Third argument 1: one image point 0.05 (about 400 SU) off, as a reflection that moved a
  // centroid: no start fits within the noise and the whole search runs before the pose is
  // refused, the live tracker's most expensive case (issue 17).
  if (state.range(2) != 0)
    for (auto& s : scenes) s.obs[0].normalized.x() += 0.05;
  DirectPoseOptions options;
  options.use_linear_start = !warm;
  size_t i = 0;
  for (auto _ : state) {
    const auto& s = scenes[i++ % kScenes];
    benchmark::DoNotOptimize(
        SolveDirectPose(s.cams,
                        s.body,
                        s.obs,
                        warm ? std::optional<RigidTransform>(s.previous) : std::nullopt,
                        options));
  }
  // Mean error over the usable results, and the fraction usable (a flagged result is not a
  // pose; OpenCV has no such flag, so all its results count).
  double err = 0;
  int usable = 0;
  for (const auto& s : scenes) {
    const auto r = SolveDirectPose(s.cams,
                                   s.body,
                                   s.obs,
                                   warm ? std::optional<RigidTransform>(s.previous) : std::nullopt,
                                   options);
    if (!r.usable()) continue;
    ++usable;
    err += geometry::RotationAngleBetween(r.global_from_body.rotation, s.truth.rotation);
  }
  state.counters["err_deg"] = err / std::max(1, usable) * 180.0 / 3.141592653589793;
  state.counters["usable"] = static_cast<double>(usable) / kScenes;
}
// Args: cameras, warm start (1) or linear three-step start (0), a gross image error (1).
BENCHMARK(BM_DirectPose)
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({2, 0, 0})
    ->Args({2, 1, 0})
    ->Args({2, 1, 1});

#ifdef LVT_HAVE_OPENCV
cv::Matx34d ProjectionMatrix(const CameraPose& c) {
  // Normalised image coordinates: P = [M | -M x_oc] (eq. 2.4), identity intrinsics.
  const Eigen::Vector3d t = -c.M * c.x_oc;
  cv::Matx34d p;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) p(r, k) = c.M(r, k);
    p(r, 3) = t(r);
  }
  return p;
}

void BM_OpenCvTriangulatePoints(benchmark::State& state) {
  const auto scenes = PointScenes(2);
  const cv::Matx34d p1 = ProjectionMatrix(scenes[0].rays[0].pose);
  const cv::Matx34d p2 = ProjectionMatrix(scenes[0].rays[1].pose);
  auto solve = [&](const PointScene& s) {
    cv::Mat x1 = (cv::Mat_<double>(2, 1) << s.rays[0].normalized.x(), s.rays[0].normalized.y());
    cv::Mat x2 = (cv::Mat_<double>(2, 1) << s.rays[1].normalized.x(), s.rays[1].normalized.y());
    cv::Mat h;
    cv::triangulatePoints(p1, p2, x1, x2, h);
    return Eigen::Vector3d(h.at<double>(0) / h.at<double>(3),
                           h.at<double>(1) / h.at<double>(3),
                           h.at<double>(2) / h.at<double>(3));
  };
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(solve(scenes[i++ % kScenes]));
  }
  double err = 0;
  for (const auto& s : scenes) err += (solve(s) - s.truth).norm();
  state.counters["err_mm"] = 1e3 * err / kScenes;
}
BENCHMARK(BM_OpenCvTriangulatePoints);

void BM_OpenCvSolvePnP(benchmark::State& state) {
  const auto scenes = PoseScenes(1);
  const bool warm = state.range(0) != 0;
  // solvePnP gives camera_from_body; global_from_body = M^T (camera_from_body) shifted by x_oc.
  auto solve = [&](const PoseScene& s) {
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const auto& o : s.obs) {
      object.emplace_back(s.body[o.marker].x(), s.body[o.marker].y(), s.body[o.marker].z());
      image.emplace_back(o.normalized.x(), o.normalized.y());
    }
    const Eigen::Matrix3d& m = s.cams[0].M;
    cv::Mat rvec(3, 1, CV_64F), tvec(3, 1, CV_64F);
    if (warm) {
      const Eigen::Vector3d rv = geometry::VectorFromRotation(m * s.previous.rotation);
      const Eigen::Vector3d tv = m * (s.previous.translation - s.cams[0].x_oc);
      for (int k = 0; k < 3; ++k) {
        rvec.at<double>(k) = rv(k);
        tvec.at<double>(k) = tv(k);
      }
    }
    cv::solvePnP(object,
                 image,
                 cv::Matx33d::eye(),
                 cv::noArray(),
                 rvec,
                 tvec,
                 warm,
                 warm ? cv::SOLVEPNP_ITERATIVE : cv::SOLVEPNP_SQPNP);
    const Eigen::Matrix3d cam_from_body =
        geometry::RotationFromVector({rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)});
    return Eigen::Matrix3d(m.transpose() * cam_from_body);
  };
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(solve(scenes[i++ % kScenes]));
  }
  double err = 0;
  for (const auto& s : scenes) err += geometry::RotationAngleBetween(solve(s), s.truth.rotation);
  state.counters["err_deg"] = err / kScenes * 180.0 / 3.141592653589793;
}
// Arg: warm start (1, SOLVEPNP_ITERATIVE from the previous pose) or cold (0, SQPnP).
BENCHMARK(BM_OpenCvSolvePnP)->Arg(0)->Arg(1);
#endif

}  // namespace
}  // namespace lvt::photogrammetry

BENCHMARK_MAIN();
