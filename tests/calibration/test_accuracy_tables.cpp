// The thesis' table 4.3 / 4.4 comparison (4.2.3) re-run in simulation: two distorted cameras
// (3.3 m baseline, 25 deg convergence, volume centre 3.5 m away), internal calibration from a
// simulated plotter, the 16-marker structure at three table angles per camera for calibration
// and at its neutral angle for verification; DLT without and with internal correction and the
// 6-DOF method; four calibrate/verify marker subsets; two assumed structure geometries.
// Prints the table written up in docs/accuracy-tables.md.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "calibration/dlt.h"
#include "calibration/internal_calibration.h"
#include "calibration/lvt_calibration.h"
#include "calibration/resection.h"
#include "physical_lab.h"

namespace lvt::calibration {
namespace {

using testing::Deg;

struct SimCamera {
  photogrammetry::CameraPose pose;  // true exterior orientation
  double d_su = 7600.0;
  Eigen::Vector2d principal_point_su = Eigen::Vector2d(2048.0, 2048.0);
  double k1 = 0.02;
  double wave_su = 4.0;
  double phase = 0.0;
  Eigen::Matrix3d camera_from_plotter = Eigen::Matrix3d::Identity();

  bool ImageCam(const Eigen::Vector3d& xc, Eigen::Vector2d* raw) const {
    if (xc.z() <= 0.0) return false;
    const Eigen::Vector2d u = xc.head<2>() / xc.z();
    Eigen::Vector2d dist = d_su * k1 * u.squaredNorm() * u;
    dist.x() += wave_su * std::sin(11.0 * u.x() + phase) * std::cos(7.0 * u.y());
    dist.y() += 0.5 * wave_su * std::cos(9.0 * u.x() + 2.0 * u.y() + phase);
    *raw = principal_point_su + d_su * u + dist;
    return raw->minCoeff() >= 0.0 && raw->maxCoeff() <= 4095.0;
  }
};

struct Calibrated {
  InternalCalibrationResult internal;
  // ubar (SU). Every image point of this scene lies in the table's usable field, so a
  // correction that is not ok is a failure, never a silent zero.
  Eigen::Vector2d Corrected(const Eigen::Vector2d& raw) const {
    const photogrammetry::CorrectionResult c = internal.table.Correct(raw);
    EXPECT_TRUE(c.usable()) << "raw " << raw.transpose() << ": " << ToString(c.status);
    return raw - internal.principal_point_su + c.correction_su;
  }
};

Calibrated InternalFor(const SimCamera& cam, std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<PlotterSample> samples;
  const double distances[2] = {1.5, 2.0};
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 51; ++j) {
      for (int i = 0; i < 51; ++i) {
        PlotterSample s;
        s.distance_index = k;
        s.distance_m = distances[k];
        s.target_m =
            (Eigen::Vector2d(23.0 + 81.0 * i, 23.0 + 81.0 * j) - Eigen::Vector2d(2048, 2048)) /
            cam.d_su * distances[k];
        Eigen::Vector2d raw;
        const Eigen::Vector3d xp(s.target_m.x(), s.target_m.y(), distances[k]);
        if (!cam.ImageCam(cam.camera_from_plotter * xp, &raw)) continue;
        s.raw_su = raw + 0.1 * Eigen::Vector2d(gauss(rng), gauss(rng));
        samples.push_back(s);
      }
    }
  }
  Calibrated c;
  c.internal = CalibrateInternal(samples);
  EXPECT_TRUE(c.internal.usable()) << c.internal.reason;
  return c;
}

Eigen::Vector3d Midpoint(const photogrammetry::Ray& a, const photogrammetry::Ray& b) {
  // Closest points of two lines (2.2.2); their midpoint is the 2-ray least-squares point.
  const Eigen::Vector3d w = a.origin - b.origin;
  const double aa = a.direction.dot(a.direction), bb = b.direction.dot(b.direction);
  const double ab = a.direction.dot(b.direction), aw = a.direction.dot(w), bw = b.direction.dot(w);
  const double den = aa * bb - ab * ab;
  const double s = (ab * bw - bb * aw) / den;
  const double t = (aa * bw - ab * aw) / den;
  return 0.5 * (a.origin + s * a.direction + b.origin + t * b.direction);
}

struct Cell {
  double mean_mm = 0.0;
  double std_mm = 0.0;
};
Cell Stats(const std::vector<double>& e) {
  Cell c;
  for (double x : e) c.mean_mm += x;
  c.mean_mm /= e.size();
  for (double x : e) c.std_mm += (x - c.mean_mm) * (x - c.mean_mm);
  c.std_mm = std::sqrt(c.std_mm / e.size());
  c.mean_mm *= 1e3;
  c.std_mm *= 1e3;
  return c;
}

TEST(AccuracyTables, Table43And44Rerun) {
  std::mt19937 rng(43);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const std::vector<Eigen::Vector3d> nominal = testing::ThesisStructure();
  // As built: the nominal plus the thesis' directly measured differences (table 4.2, mm).
  const double diff_mm[16][3] = {{-2.9, 1.5, 1.6},
                                 {-2.0, 1.0, -1.4},
                                 {-2.2, 0.1, -2.6},
                                 {-3.4, -0.4, -4.7},
                                 {-3.8, -1.3, -2.7},
                                 {-4.3, -0.2, -1.3},
                                 {-3.7, 0.3, 1.5},
                                 {-3.1, 1.2, 1.5},
                                 {-1.9, 0.9, -2.3},
                                 {-1.4, 0.1, -2.8},
                                 {-1.7, -1.6, -7.1},
                                 {-3.4, -1.3, -8.7},
                                 {-4.5, -0.1, -5.0},
                                 {-4.8, -0.1, 1.5},
                                 {-4.4, 1.9, 4.6},
                                 {-2.1, 2.7, 1.0}};
  std::vector<Eigen::Vector3d> as_built;
  for (int i = 0; i < 16; ++i) {
    as_built.push_back(nominal[i] +
                       1e-3 * Eigen::Vector3d(diff_mm[i][0], diff_mm[i][1], diff_mm[i][2]));
  }
  // Assumed geometries: "direct" = as built measured to +-0.3 mm; "camera" = as built with the
  // systematic +2.5 mm z offset and ~1 mm scatter the thesis found in its camera measurement.
  std::vector<Eigen::Vector3d> assumed_direct, assumed_camera;
  for (int i = 0; i < 16; ++i) {
    assumed_direct.push_back(as_built[i] +
                             3e-4 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
    assumed_camera.push_back(as_built[i] + Eigen::Vector3d(0, 0, 2.5e-3) +
                             1e-3 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
  }

  // Cameras: 3.3 m baseline, each converging 25 deg on a point 3.5 m away; marker side -z.
  SimCamera cams[2];
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d centre((k == 0 ? -1.65 : 1.65), 0.0, -3.5);
    const Eigen::Vector3d z = (-centre).normalized();
    const Eigen::Vector3d y = -Eigen::Vector3d::UnitY();
    const Eigen::Vector3d x = y.cross(z).normalized();
    cams[k].pose.M.row(0) = x.transpose();
    cams[k].pose.M.row(1) = z.cross(x).transpose();
    cams[k].pose.M.row(2) = z.transpose();
    cams[k].pose.x_oc = centre;
    cams[k].k1 = k == 0 ? 0.02 : -0.015;
    cams[k].phase = k == 0 ? 0.0 : 1.3;
    cams[k].principal_point_su = k == 0 ? Eigen::Vector2d(2053, 2044) : Eigen::Vector2d(2042, 2051);
    cams[k].camera_from_plotter = testing::RandomSmallRotation(rng, Deg(0.3));
  }
  const Calibrated internal[2] = {InternalFor(cams[0], rng), InternalFor(cams[1], rng)};
  const double noise_su = 0.2;  // 300 averaged frames

  const auto observe = [&](int k, const Eigen::Vector3d& x, Eigen::Vector2d* raw) {
    if (!cams[k].ImageCam(cams[k].pose.M * (x - cams[k].pose.x_oc), raw)) return false;
    *raw += noise_su * Eigen::Vector2d(gauss(rng), gauss(rng));
    return true;
  };
  // Calibration data: per camera, the structure pointed at it and +-30 deg from there.
  struct Obs {
    int marker;
    double table;
    Eigen::Vector2d raw;
  };
  std::vector<Obs> calib[2];
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d c = cams[k].pose.x_oc;
    const double facing = std::atan2(-c.x(), -c.z());
    for (double offset : {Deg(-30.0), 0.0, Deg(30.0)}) {
      for (int m = 0; m < 16; ++m) {
        Obs o{m, facing + offset, {}};
        if (observe(k, StructurePointAtTableAngle(as_built[m], o.table), &o.raw))
          calib[k].push_back(o);
      }
    }
  }
  // Verification: neutral position, both cameras.
  std::vector<Eigen::Vector2d> verify[2];
  for (int k = 0; k < 2; ++k) {
    for (int m = 0; m < 16; ++m) {
      Eigen::Vector2d raw;
      EXPECT_TRUE(observe(k, as_built[m], &raw));
      verify[k].push_back(raw);
    }
  }

  const std::vector<int> all16 = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  const std::vector<int> inner8 = {0, 1, 2, 3, 4, 5, 6, 7}, outer8 = {8, 9, 10, 11, 12, 13, 14, 15};
  const std::vector<int> upper7 = {0, 1, 2, 8, 9, 10, 15}, lower7 = {4, 5, 6, 11, 12, 13, 14};
  struct Case {
    const char* calibrate;
    const char* verify_name;
    std::vector<int> cal, ver;
  };
  const Case cases[4] = {{"all 16", "all 16", all16, all16},
                         {"inner 8", "outer 8", inner8, outer8},
                         {"upper 7", "lower 7", upper7, lower7},
                         {"lower 7", "upper 7", lower7, upper7}};

  // Upper bounds of each cell's mean error, mm, [geometry][case][method]: the figures this
  // seeded run gives (docs/accuracy-tables.md) plus 25 % and 0.2 mm, so a change that makes
  // any method worse shows here.
  const double bound_mm[2][4][3] = {
      {{2.0, 2.0, 2.8}, {3.4, 3.4, 3.6}, {4.3, 3.8, 3.1}, {4.9, 6.7, 3.3}},
      {{0.6, 0.5, 0.5}, {1.2, 1.0, 0.6}, {2.7, 1.7, 0.6}, {2.1, 1.6, 0.6}}};
  for (int geometry = 0; geometry < 2; ++geometry) {
    const std::vector<Eigen::Vector3d>& assumed = geometry == 0 ? assumed_camera : assumed_direct;
    std::printf("\nTable 4.%d re-run (%s structure geometry): mean/(std) 3D error, mm\n",
                geometry == 0 ? 3 : 4,
                geometry == 0 ? "camera measured" : "directly measured");
    std::printf("| Calibrated | Verified | DLT without internal | DLT with internal | 6 DOF |\n");
    std::printf("|---|---|---|---|---|\n");
    for (int case_index = 0; case_index < 4; ++case_index) {
      const Case& cs = cases[case_index];
      Cell cells[3];
      for (int method = 0; method < 3; ++method) {
        DltCoefficients L[2];
        photogrammetry::CameraPose pose[2];
        for (int k = 0; k < 2; ++k) {
          std::vector<Eigen::Vector3d> pts;
          std::vector<Eigen::Vector2d> img;
          for (const Obs& o : calib[k]) {
            if (std::find(cs.cal.begin(), cs.cal.end(), o.marker) == cs.cal.end()) continue;
            pts.push_back(StructurePointAtTableAngle(assumed[o.marker], o.table));
            img.push_back(method == 0 ? o.raw : internal[k].Corrected(o.raw));
          }
          if (method < 2) {
            const DltResult r = CalibrateDlt(pts, img);
            ASSERT_TRUE(r.usable()) << r.reason;
            L[k] = r.L;
          } else {
            for (auto& p : img) p /= internal[k].internal.principal_distance_su;
            const ResectionResult r = Resect(pts, img);
            ASSERT_TRUE(r.usable()) << r.reason;
            pose[k] = r.pose;
          }
        }
        std::vector<double> errors;
        for (int m : cs.ver) {
          Eigen::Vector3d x;
          if (method < 2) {
            std::vector<DltView> views;
            for (int k = 0; k < 2; ++k) {
              views.push_back(
                  {L[k], method == 0 ? verify[k][m] : internal[k].Corrected(verify[k][m])});
            }
            const DltReconstruction rec = ReconstructDlt(views);
            ASSERT_TRUE(rec.usable());
            x = rec.point;
          } else {
            photogrammetry::Ray rays[2];
            for (int k = 0; k < 2; ++k) {
              const Eigen::Vector2d n =
                  internal[k].Corrected(verify[k][m]) / internal[k].internal.principal_distance_su;
              rays[k] = photogrammetry::RayThroughNormalized(pose[k], n);
            }
            x = Midpoint(rays[0], rays[1]);
          }
          errors.push_back((x - assumed[m]).norm());
        }
        cells[method] = Stats(errors);
      }
      std::printf("| %s | %s | %.1f/(%.1f) | %.1f/(%.1f) | %.1f/(%.1f) |\n",
                  cs.calibrate,
                  cs.verify_name,
                  cells[0].mean_mm,
                  cells[0].std_mm,
                  cells[1].mean_mm,
                  cells[1].std_mm,
                  cells[2].mean_mm,
                  cells[2].std_mm);
      for (int method = 0; method < 3; ++method) {
        EXPECT_LT(cells[method].mean_mm, 1.25 * bound_mm[geometry][case_index][method] + 0.2)
            << cs.calibrate << ", method " << method;
        // Noise of 0.2 SU alone leaves more than this; zero would mean the data were not used.
        EXPECT_GT(cells[method].mean_mm, 0.1);
      }
      if (geometry == 1) {
        // With accurate geometry the internal correction must help the DLT and the 6-DOF
        // method must not be worse than the corrected DLT by more than the noise.
        EXPECT_LT(cells[1].mean_mm, cells[0].mean_mm + 0.05) << cs.calibrate;
        EXPECT_LT(cells[2].mean_mm, cells[1].mean_mm + 0.1) << cs.calibrate;
      }
    }
  }
}

}  // namespace
}  // namespace lvt::calibration
