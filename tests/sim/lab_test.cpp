// The lab as a whole: determinism, subjects, occlusion and reflections, consistency of the
// images with the ground truth, and the calibration protocol.
#include "sim/lab.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>
#include <string>

#include "sim/calibration_run.h"
#include "test_lab_spec.h"

namespace lvt::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Keeps every mirror pointed at the subject's pelvis (what mirror-controller will do from
// images; here from truth, which is fine for a test of the lab itself).
void Track(Lab& lab) {
  const GroundTruth truth = lab.Truth(lab.now_ns());
  Eigen::Vector3d pelvis = Eigen::Vector3d::Zero();
  for (const BodyPose& b : truth.bodies) {
    if (b.name == "pelvis") pelvis = b.global_from_body_translation_m;
  }
  for (int id : lab.unit_ids()) {
    const auto& e = lab.unit(id).spec().encoder;
    const double angle = 2.0 * kPi * static_cast<double>(lab.ReadEncoder(id, lab.now_ns()).count) /
                         static_cast<double>(e.counts_per_rev);
    const double error = std::remainder(AimAngle(lab.unit(id), pelvis) - angle, 2.0 * kPi);
    lab.CommandServoVelocity(id, std::clamp(12.0 * error, -12.0, 12.0));
  }
}

// Runs the lab for `seconds`, tracking, and prints every frame and encoder reading as text.
std::string RunAndRecord(LabSpec spec, double seconds) {
  Lab lab(spec);
  std::ostringstream out;
  const std::int64_t period = lab.frame_period_ns(1);
  const int frames = static_cast<int>(seconds * 1e9 / static_cast<double>(period));
  for (int f = 0; f < frames; ++f) {
    const std::int64_t t = lab.now_ns();
    Track(lab);
    lab.Step(t + period);
    for (int id : lab.unit_ids()) {
      const CameraFrame frame = lab.CaptureFrame(id, t);
      out << "F " << id << " " << frame.frame_start_ns;
      for (const RawPoint& p : frame.points) {
        out << " " << p.marker_id << ":" << p.sample_time_ns << ":" << p.u_su << ":" << p.v_su
            << ":" << p.intensity;
      }
      out << "\nE " << id << " " << lab.ReadEncoder(id, t).count << "\n";
    }
  }
  return out.str();
}

TEST(Lab, SameSeedSameBytesDifferentSeedDifferentNoise) {
  LabSpec spec = testing::DefaultLab2();
  const std::string a = RunAndRecord(spec, 1.0);
  const std::string b = RunAndRecord(spec, 1.0);
  EXPECT_EQ(a, b);
  EXPECT_GT(a.size(), 10000u);
  spec.seed = 2;
  const std::string c = RunAndRecord(spec, 1.0);
  EXPECT_NE(a, c);
  // Different noise, same lab: the first frame's points differ by noise-sized amounts.
  std::istringstream sa(a), sc(c);
  std::string la, lc;
  int lines = 0, differing = 0;
  while (std::getline(sa, la) && std::getline(sc, lc)) {
    if (la.rfind("F ", 0) != 0 || la.find(':') == std::string::npos) continue;
    ++lines;
    differing += la != lc;
  }
  EXPECT_GT(lines, 100);
  EXPECT_GT(differing, lines * 9 / 10);
}

TEST(Lab, WalkerIsSeenOccludedAndReflected) {
  LabSpec spec = testing::DefaultLab2();
  // The rays of the two ideal images must meet at the emission centre to 1e-6 m: the
  // geometry is exact. The view-dependent emission point (3.3.2) moves each camera's source
  // by up to 0.25 mm on purpose, so it is off here (tests/sim/references_test.cpp checks it).
  spec.led.emission_shift_max_m = 0.0;
  Lab lab(spec);
  std::map<int, int> seen;  // unit 1, by marker
  std::map<int, int> pulsed;
  int reflected = 0;
  int direct_samples = 0;
  int consistent = 0;
  double worst = 0.0;
  const std::int64_t period = lab.frame_period_ns(1);
  // 6 s: the walker crosses the 7.3 m area at 1.4 m/s.
  for (int f = 0; f < 1200; ++f) {
    const std::int64_t t = lab.now_ns();
    Track(lab);
    lab.Step(t + period);
    std::vector<SampleTruth> s1, s2;
    const CameraFrame frame = lab.CaptureFrame(1, t, &s1);
    lab.CaptureFrame(2, t, &s2);
    ASSERT_EQ(s1.size(), s2.size());
    for (std::size_t k = 0; k < s1.size(); ++k) {
      ++pulsed[s1[k].marker_id];
      if (s1[k].detected) ++seen[s1[k].marker_id];
      reflected += s1[k].reflections > 0;
      if (k > 0) {
        EXPECT_EQ(s1[k].sample_time_ns - s1[k - 1].sample_time_ns, lab.pulse_period_ns());
      }
      // Both units saw the same pulse directly: triangulate the true rays (physical virtual
      // cameras at the sampled mirror angles) and compare with the ground truth then.
      if (f % 10 == 0 && s1[k].direct_path_visible && s2[k].direct_path_visible) {
        ++direct_samples;
        Eigen::Vector3d origin[2];
        Eigen::Vector3d direction[2];
        const SampleTruth* s[2] = {&s1[k], &s2[k]};
        for (int u = 0; u < 2; ++u) {
          const int id = u + 1;
          const VirtualCameraTruth v = lab.TrueVirtualCamera(id, s[u]->mirror_angle_rad);
          origin[u] = v.x_oc;
          direction[u] =
              (v.M.inverse() * lab.unit(id).sensor().DirectionThrough(s[u]->ideal_su)).normalized();
        }
        // Closest point between the two rays (midpoint).
        const Eigen::Vector3d w = origin[0] - origin[1];
        const double b = direction[0].dot(direction[1]);
        const double d = direction[0].dot(w);
        const double e = direction[1].dot(w);
        const double denom = 1.0 - b * b;
        const double s0 = (b * e - d) / denom;
        const double s1v = (e - b * d) / denom;
        const Eigen::Vector3d point =
            0.5 * (origin[0] + s0 * direction[0] + origin[1] + s1v * direction[1]);
        const GroundTruth truth = lab.Truth(s1[k].sample_time_ns);
        for (const MarkerTruth& m : truth.markers) {
          if (m.marker_id != s1[k].marker_id) continue;
          worst = std::max(worst, (m.position_m - point).norm());
          ++consistent;
        }
      }
    }
    (void)frame;
  }
  EXPECT_GT(direct_samples, 500);
  EXPECT_EQ(consistent, direct_samples);
  EXPECT_LT(worst, 1e-6);
  // Right-side clusters (facing the units) are seen most of the time, left-side ones are
  // mostly hidden by the body or facing away.
  int right_seen = 0, right_pulsed = 0, left_seen = 0, left_pulsed = 0;
  for (const auto& [id, n] : pulsed) {
    if (id >= 5 && id <= 16) {
      right_seen += seen[id];
      right_pulsed += n;
    } else if (id >= 17 && id <= 28) {
      left_seen += seen[id];
      left_pulsed += n;
    }
  }
  EXPECT_GT(static_cast<double>(right_seen) / right_pulsed, 0.6);
  EXPECT_LT(static_cast<double>(left_seen) / left_pulsed, 0.35);
  // The specular floor puts foot-marker reflections into view.
  EXPECT_GT(reflected, 50);
}

TEST(Lab, SubjectsMoveAtTheirSpeeds) {
  for (const auto& [scenario, speed] : std::vector<std::pair<std::string, double>>{
           {"walker", 1.4}, {"runner", 4.0}, {"sprinter", 10.0}}) {
    LabSpec spec = testing::DefaultLab2();
    spec.subject.scenario = scenario;
    spec.subject.path_length_m = 100.0;
    const Lab lab(spec);
    auto pelvis = [&](std::int64_t t) {
      for (const BodyPose& b : lab.Truth(t).bodies) {
        if (b.name == "pelvis") return b.global_from_body_translation_m;
      }
      return Eigen::Vector3d(Eigen::Vector3d::Zero());
    };
    const double moved = (pelvis(1000000000) - pelvis(0)).head<2>().norm();
    EXPECT_NEAR(moved, speed, 0.02 * speed) << scenario;
    // Feet stay on (never below) the floor.
    for (std::int64_t t = 0; t < 2000000000; t += 10000000) {
      for (const MarkerTruth& m : lab.Truth(t).markers) {
        EXPECT_GT(m.position_m.z(), -0.01) << scenario;
      }
    }
  }
  // The blind-mobility walk wanders inside its area.
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "blind-walk";
  const Lab lab(spec);
  for (std::int64_t t = 0; t < 120000000000; t += 500000000) {
    for (const BodyPose& b : lab.Truth(t).bodies) {
      if (b.name != "pelvis") continue;
      EXPECT_GE(b.global_from_body_translation_m.x(), -0.1);
      EXPECT_LE(b.global_from_body_translation_m.x(), 7.4);
      EXPECT_GE(b.global_from_body_translation_m.y(), -0.1);
      EXPECT_LE(b.global_from_body_translation_m.y(), 3.1);
    }
  }
}

TEST(Lab, StaticStructureVisitsTheFortyTwoPositions) {
  LabSpec spec = testing::DefaultLab2();
  spec.subject.scenario = "static-structure";
  const Lab lab(spec);
  std::vector<Eigen::Vector3d> origins;
  for (int k = 0; k < 42; ++k) {
    const auto t = static_cast<std::int64_t>((k + 0.5) * spec.subject.static_dwell_s * 1e9);
    const GroundTruth truth = lab.Truth(t);
    ASSERT_EQ(truth.markers.size(), 16u);
    ASSERT_EQ(truth.bodies.size(), 1u);
    origins.push_back(truth.bodies[0].global_from_body_translation_m);
    // The post top follows the floor's height map: a few mm.
    EXPECT_NEAR(origins.back().z(), spec.structure.post_top_height_m, 0.004);
  }
  for (int a = 0; a < 42; ++a) {
    for (int b = a + 1; b < 42; ++b) {
      EXPECT_GT((origins[a] - origins[b]).norm(), 0.4);
    }
  }
}

TEST(Lab, FourUnitLabSeesBothSides) {
  Lab lab(testing::DefaultLab4());
  ASSERT_EQ(lab.unit_ids().size(), 4u);
  std::map<int, int> right, left;
  const std::int64_t period = lab.frame_period_ns(1);
  for (int f = 0; f < 600; ++f) {
    const std::int64_t t = lab.now_ns();
    Track(lab);
    lab.Step(t + period);
    for (int id : lab.unit_ids()) {
      for (const RawPoint& p : lab.CaptureFrame(id, t).points) {
        if (p.marker_id >= 5 && p.marker_id <= 16) ++right[id];
        if (p.marker_id >= 17 && p.marker_id <= 28) ++left[id];
      }
    }
  }
  EXPECT_GT(right[1], left[1]);
  EXPECT_GT(right[2], left[2]);
  EXPECT_GT(left[3], right[3]);
  EXPECT_GT(left[4], right[4]);
}

// The calibration protocol, shrunk: every LVT observation must agree with the truth it was
// made from (true structure pose and as-built markers, physical virtual camera at the
// encoder's angle) up to distortion, bias, encoder error and averaged noise.
TEST(CalibrationRun, ObservationsAgreeWithTruth) {
  LabSpec spec = testing::DefaultLab2();
  spec.plotter.grid_nodes = 9;
  spec.calibration.frames_per_observation = 12;
  spec.calibration.placements.resize(2);
  // Reflections and the background light's pull are not in the expected image below (their
  // physics is tested in sim/reflection); the walls are reflectors too.
  spec.reflectors.clear();
  spec.calibration.floor_covered = true;
  spec.background.intensity = 0.0;
  Lab lab(spec);
  const CalibrationRun run = RunCalibration(lab, {});
  EXPECT_EQ(run.plotter.size(), 2u * 2u * 81u);
  double min_u = 1e9, max_u = -1e9;
  for (const PlotterRecord& r : run.plotter) {
    EXPECT_EQ(r.image.samples, 12);
    min_u = std::min(min_u, r.image.mean_su.x());
    max_u = std::max(max_u, r.image.mean_su.x());
    EXPECT_GT(r.image.intensity, 8.0);
  }
  EXPECT_LT(min_u, 300.0);
  EXPECT_GT(max_u, 3800.0);
  ASSERT_EQ(run.placements.size(), 2u);
  ASSERT_GT(run.lvt.size(), 150u);
  double worst = 0.0;
  for (const LvtRecord& r : run.lvt) {
    const PlacementRecord& p = run.placements[static_cast<std::size_t>(r.placement)];
    const double table = 2.0 * kPi * static_cast<double>(r.table_step) / 36000.0;
    const Eigen::Vector3d marker =
        p.global_from_structure_translation_m +
        Eigen::AngleAxisd(table, p.table_axis_direction) * p.global_from_structure_rotation *
            lab.structure().emission_centres()[static_cast<std::size_t>(r.marker_index - 1)];
    const double angle = 2.0 * kPi * static_cast<double>(r.encoder_count) / 655360.0;
    const VirtualCameraTruth v = lab.TrueVirtualCamera(r.unit_id, angle);
    const SelspotSensor& sensor = lab.unit(r.unit_id).sensor();
    const Eigen::Vector3d in_camera = v.M * (marker - v.x_oc);
    const Eigen::Vector2d ideal = sensor.IdealImage(in_camera);
    const Eigen::Vector2d expected = ideal + sensor.Distortion(ideal, in_camera.z()) +
                                     sensor.IntensityBias(ideal, r.image.intensity);
    // Encoder error (<= 30 arcsec ~ 1.1 SU), intensity rounding in the bias, noise / sqrt(12).
    const double residual = (r.image.mean_su - expected).norm();
    const double noise_of_mean =
        r.image.std_su.norm() / std::sqrt(static_cast<double>(r.image.samples));
    worst = std::max(worst, residual);
    EXPECT_LT(residual, 1.5 + 4.0 * noise_of_mean)
        << "unit " << r.unit_id << " marker " << r.marker_index;
    EXPECT_LT((r.image.mean_su - ideal).norm(), 25.0);
  }
  std::printf("calibration run: %zu plotter rows, %zu lvt rows, worst residual %.2f SU\n",
              run.plotter.size(),
              run.lvt.size(),
              worst);
}

}  // namespace
}  // namespace lvt::sim
