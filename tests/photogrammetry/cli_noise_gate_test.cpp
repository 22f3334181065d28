// `lvt triangulate` end to end on a multi-camera case this test makes itself (issue 18): four
// cameras calibrated "with OpenCV" (K, distortion, Rodrigues vector, translation, as
// cv::calibrateCamera reports them), 500 points seen by all four, keypoint-like observations
// whose noise grows as their confidence falls, and 3 % gross outliers (another body part
// detected). The command is run as a user would: with the defaults (skew gate, no weights),
// with a weight column and --image-sigma, and with a sigma column. The figures are printed.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "geometry/rotation.h"
#include "photogrammetry/opencv_lens.h"
#include "process_util.h"

namespace lvt::photogrammetry {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr double kSigmaFullConfidencePx = 0.8;  // pixels at confidence 1
constexpr int kFrames = 100, kMarkers = 5;

struct Camera {
  OpenCvLens lens;
  Eigen::Vector3d rvec, tvec;
  CameraPose pose;
};

// Four 1920x1080 cameras 4 m from the volume's centre, 90 degrees apart, 1.2 m up.
std::vector<Camera> MakeCameras() {
  std::vector<Camera> cams;
  for (int i = 0; i < 4; ++i) {
    const double az = 0.5 * M_PI * i + 0.3;
    const Eigen::Vector3d centre(4.0 * std::cos(az), 4.0 * std::sin(az), 1.2);
    const Eigen::Vector3d z = (Eigen::Vector3d(0, 0, 1.0) - centre).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();  // image right
    Eigen::Matrix3d r;
    r.row(0) = x;
    r.row(1) = z.cross(x);  // image down
    r.row(2) = z;
    Camera c;
    c.lens.fx = 1400 + 10 * i;
    c.lens.fy = 1395 + 10 * i;
    c.lens.cx = 960 + 3 * i;
    c.lens.cy = 540 - 2 * i;
    c.lens.k1 = -0.28;
    c.lens.k2 = 0.09;
    c.lens.p1 = 4e-4;
    c.lens.p2 = -3e-4;
    c.rvec = geometry::VectorFromRotation(r);
    c.tvec = -r * centre;
    c.pose = PoseFromOpenCv(c.rvec, c.tvec);
    cams.push_back(c);
  }
  return cams;
}

std::string Json(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

void WriteCameras(const std::vector<Camera>& cams, const fs::path& path) {
  std::ofstream out(path);
  out.precision(17);
  out << "[\n";
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const OpenCvLens& l = cams[i].lens;
    out << "  {\"id\": \"cam" << i << "\", \"K\": [[" << l.fx << ", 0, " << l.cx << "], [0, "
        << l.fy << ", " << l.cy << "], [0, 0, 1]],\n   \"dist\": [" << l.k1 << ", " << l.k2 << ", "
        << l.p1 << ", " << l.p2 << "], \"rvec\": " << Json(cams[i].rvec)
        << ", \"tvec\": " << Json(cams[i].tvec) << "}" << (i + 1 < cams.size() ? "," : "") << "\n";
  }
  out << "]\n";
}

struct Observation {
  int frame, marker, camera;
  Eigen::Vector2d pixel;
  double confidence;
  bool outlier;
};

struct Case {
  std::map<std::pair<int, int>, Eigen::Vector3d> truth;
  std::vector<Observation> observations;
  std::set<std::pair<int, int>> with_outlier;
};

Case MakeCase(const std::vector<Camera>& cams) {
  std::mt19937_64 rng(2018);
  std::uniform_real_distribution<double> box(-0.8, 0.8), height(0.1, 1.9), conf(0.3, 1.0),
      unit(0.0, 1.0), shift(25.0, 60.0), angle(0.0, 2 * M_PI);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Case c;
  for (int f = 0; f < kFrames; ++f) {
    for (int m = 0; m < kMarkers; ++m) {
      const Eigen::Vector3d x(box(rng), box(rng), height(rng));
      c.truth[{f, m}] = x;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d n = ProjectNormalized(cams[k].pose, x);
        Observation o{f, m, k, cams[k].lens.Distort(n), conf(rng), unit(rng) < 0.03};
        o.pixel += kSigmaFullConfidencePx / o.confidence * Eigen::Vector2d(gauss(rng), gauss(rng));
        if (o.outlier) {
          const double a = angle(rng);
          o.pixel += shift(rng) * Eigen::Vector2d(std::cos(a), std::sin(a));
          c.with_outlier.insert({f, m});
        }
        c.observations.push_back(o);
      }
    }
  }
  return c;
}

// column: "" (none), "weight" (confidence^2) or "sigma" (kSigmaFullConfidencePx / confidence).
void WriteObservations(const Case& c, const std::string& column, const fs::path& path) {
  std::ofstream out(path);
  out.precision(12);
  out << "frame,marker,camera,u,v" << (column.empty() ? "" : "," + column) << "\n";
  for (const Observation& o : c.observations) {
    out << o.frame << "," << o.marker << ",cam" << o.camera << "," << o.pixel.x() << ","
        << o.pixel.y();
    if (column == "weight") out << "," << o.confidence * o.confidence;
    if (column == "sigma") out << "," << kSigmaFullConfidencePx / o.confidence;
    out << "\n";
  }
}

struct Point {
  Eigen::Vector3d x;
  int n_rays = 0;
  double rms = 0.0;
  std::string dropped;
};

std::map<std::pair<int, int>, Point> ReadPoints(const fs::path& path) {
  std::map<std::pair<int, int>, Point> points;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,marker,x,y,z,skew,n_rays,reprojection_rms,chi_square,dropped_cameras");
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string field; std::getline(s, field, ',');) f.push_back(field);
    if (f.size() < 9) continue;
    Point p;
    p.x = Eigen::Vector3d(std::stod(f[2]), std::stod(f[3]), std::stod(f[4]));
    p.n_rays = std::stoi(f[6]);
    p.rms = std::stod(f[7]);
    p.dropped = f.size() > 9 ? f[9] : "";
    points[{std::stoi(f[0]), std::stoi(f[1])}] = p;
  }
  return points;
}

struct CliRun {
  int exit_code = -1;
  std::map<std::pair<int, int>, Point> points;
  nlohmann::json report;
};

CliRun Triangulate(const fs::path& dir, const std::string& name, std::vector<std::string> extra) {
  std::vector<std::string> argv = {(test::BinaryDir() / "bin" / "lvt").string(),
                                   "triangulate",
                                   "--cameras",
                                   (dir / "cams.json").string(),
                                   "--observations",
                                   (dir / (name + ".csv")).string(),
                                   "--output",
                                   (dir / (name + "-points.csv")).string(),
                                   "--report",
                                   (dir / (name + "-report.json")).string()};
  argv.insert(argv.end(), extra.begin(), extra.end());
  test::Child child(argv);
  CliRun run;
  run.exit_code = child.Wait(60s).value_or(-1);
  EXPECT_EQ(run.exit_code, 0) << child.output();
  run.points = ReadPoints(dir / (name + "-points.csv"));
  std::ifstream report(dir / (name + "-report.json"));
  run.report = nlohmann::json::parse(report, nullptr, false);
  return run;
}

struct Figures {
  int written = 0, gross = 0;
  double mean_error_mm = 0.0;
};

// Written points, how many are more than 20 mm off (a gross error: an outlier got through),
// and the mean error of the others.
Figures Judge(const Case& c, const CliRun& run) {
  Figures f;
  int good = 0;
  for (const auto& [key, p] : run.points) {
    const double error_mm = 1e3 * (p.x - c.truth.at(key)).norm();
    ++f.written;
    if (error_mm > 20.0) {
      ++f.gross;
    } else {
      f.mean_error_mm += error_mm;
      ++good;
    }
  }
  if (good > 0) f.mean_error_mm /= good;
  return f;
}

TEST(CliTriangulate, WeightsAndTheNoiseGateOnOpenCvCameras) {
  const fs::path dir = test::ScratchFolder("photogrammetry", "cli-noise-gate");
  const std::vector<Camera> cams = MakeCameras();
  const Case c = MakeCase(cams);
  WriteCameras(cams, dir / "cams.json");
  WriteObservations(c, "", dir / "plain.csv");
  WriteObservations(c, "weight", dir / "weight.csv");
  WriteObservations(c, "sigma", dir / "sigma.csv");

  const CliRun plain = Triangulate(dir, "plain", {});
  const CliRun weighted = Triangulate(dir, "weight", {"--image-sigma", "0.8"});
  const CliRun sigma = Triangulate(dir, "sigma", {});
  const Figures fp = Judge(c, plain), fw = Judge(c, weighted), fs_ = Judge(c, sigma);
  const int n = kFrames * kMarkers;
  std::printf(
      "[measured] %d points, %zu with an outlier ray; written / gross (>20 mm) / mean error of "
      "the rest:\n  defaults (skew gate): %d / %d / %.2f mm\n  weight + --image-sigma 0.8: %d / "
      "%d / %.2f mm\n  sigma column: %d / %d / %.2f mm\n",
      n,
      c.with_outlier.size(),
      fp.written,
      fp.gross,
      fp.mean_error_mm,
      fw.written,
      fw.gross,
      fw.mean_error_mm,
      fs_.written,
      fs_.gross,
      fs_.mean_error_mm);

  // The same noise model given two ways gives the same points.
  ASSERT_EQ(weighted.points.size(), sigma.points.size());
  for (const auto& [key, p] : weighted.points) {
    ASSERT_TRUE(sigma.points.count(key));
    EXPECT_LT((p.x - sigma.points.at(key).x).norm(), 1e-8);  // POINTS.csv has 10 digits
  }
  // No gross error is published, and nearly every point is: of the clean points the gate
  // refuses a fraction 0.001; a point with an outlier keeps its three good rays.
  EXPECT_EQ(fw.gross, 0);
  EXPECT_GE(fw.written, n - 5);
  // Every outlier ray is the one dropped, and clean points keep all four rays but for the
  // false alarms (expected 0.5 of ~440; at most 3).
  int outliers_dropped = 0, outliers = 0, clean_cut = 0;
  for (const Observation& o : c.observations) {
    if (!o.outlier) continue;
    ++outliers;
    const auto it = weighted.points.find({o.frame, o.marker});
    if (it != weighted.points.end() &&
        it->second.dropped.find("cam" + std::to_string(o.camera)) != std::string::npos)
      ++outliers_dropped;
  }
  for (const auto& [key, p] : weighted.points)
    if (!c.with_outlier.count(key) && p.n_rays < 4) ++clean_cut;
  EXPECT_GE(outliers_dropped, outliers - 1);
  EXPECT_LE(clean_cut, 3);
  std::printf("[measured] noise gate: %d of %d outlier rays dropped, %d clean points cut\n",
              outliers_dropped,
              outliers,
              clean_cut);
  // The weights pay: on the points both runs wrote, weighted points are closer to the truth.
  double err_plain = 0.0, err_weighted = 0.0;
  int common = 0;
  for (const auto& [key, p] : plain.points) {
    if (!weighted.points.count(key) || c.with_outlier.count(key)) continue;
    err_plain += (p.x - c.truth.at(key)).norm();
    err_weighted += (weighted.points.at(key).x - c.truth.at(key)).norm();
    ++common;
  }
  ASSERT_GT(common, 50);
  EXPECT_LT(err_weighted, 0.9 * err_plain);
  std::printf(
      "[measured] %d clean points in both: mean error %.2f mm unweighted, %.2f mm weighted\n",
      common,
      1e3 * err_plain / common,
      1e3 * err_weighted / common);
  // The report says what happened.
  ASSERT_TRUE(weighted.report.is_object());
  EXPECT_EQ(weighted.report.at("points_written").get<int>(), fw.written);
  EXPECT_EQ(weighted.report.at("gate").at("kind").get<std::string>(),
            "chi-square of reprojection residuals");
  EXPECT_GT(weighted.report.at("reprojection_rms_median").get<double>(), 0.3);
  EXPECT_LT(weighted.report.at("reprojection_rms_median").get<double>(), 3.0);
}

}  // namespace
}  // namespace lvt::photogrammetry
