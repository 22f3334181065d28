// A known geometry for the tracker's tests and benchmark: units built the thesis' way (a
// camera looking up into a mirror at 45 degrees that turns about the vertical; 5.2.3), mirror
// angles that change linearly in time, and frames whose markers are imaged at the mirror angle
// of their own LED pulse. Independent of the virtual lab, so a failure here is the tracker's.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include "calibration/mirror_model.h"
#include "photogrammetry/camera_model.h"
#include "tracker_core.h"

namespace lvt::tracker::testing {

inline constexpr std::int64_t kPulseNs = 100'000;            // SELSPOT II LED slot
inline constexpr std::int64_t kFramePeriodNs = 5'000'000;    // 200 Hz
inline constexpr std::int64_t kEncoderPeriodNs = 1'000'000;  // 1 kHz

// Camera at `camera_m` looking up (+z) into a mirror 0.2 m above it, tilted 45 degrees, that
// turns about the vertical and at theta = 0 sends the view along `look` (horizontal).
inline calibration::UnitModel MakeUnit(const Eigen::Vector3d& camera_m,
                                       const Eigen::Vector3d& look) {
  photogrammetry::CameraPose camera;
  camera.M = Eigen::Matrix3d::Identity();
  camera.x_oc = camera_m;
  const Eigen::Vector3d normal = (look.normalized() - Eigen::Vector3d::UnitZ()).normalized();
  return calibration::UnitFromPhysical(
      camera, Eigen::Vector3d::UnitZ(), camera_m + Eigen::Vector3d(0, 0, 0.2), normal);
}

// The encoder angle at which `point` is nearest the image centre (a coarse-to-fine search).
inline double AimAngle(const calibration::UnitModel& unit, const Eigen::Vector3d& point) {
  double best = 0.0;
  double best_err = 1e300;
  for (double step : {0.05, 0.005, 0.0005, 0.00005}) {
    const double centre = best;
    for (int k = -40; k <= 40; ++k) {
      const double a = centre + k * step;
      const auto n =
          photogrammetry::ProjectNormalizedChecked(calibration::VirtualCamera(unit, a), point);
      if (!n) continue;
      if (n->norm() < best_err) {
        best_err = n->norm();
        best = a;
      }
    }
  }
  return best;
}

// A mirror turning at a constant rate: angle(t) = angle0 + rate * (t - t0).
struct MirrorMotion {
  double angle0_rad = 0.0;
  double rate_rad_s = 0.0;
  std::int64_t t0_ns = 0;
  double At(std::int64_t t_ns) const {
    return angle0_rad + rate_rad_s * 1e-9 * static_cast<double>(t_ns - t0_ns);
  }
};

struct SyntheticUnit {
  int unit_id = 1;
  calibration::UnitModel model;
  MirrorMotion mirror;
};

// Encoder samples on the 1 kHz grid in [from_ns, to_ns].
inline std::vector<std::pair<std::int64_t, double>> EncoderSamples(const SyntheticUnit& unit,
                                                                   std::int64_t from_ns,
                                                                   std::int64_t to_ns) {
  std::vector<std::pair<std::int64_t, double>> out;
  std::int64_t t = (from_ns / kEncoderPeriodNs) * kEncoderPeriodNs;
  if (t < from_ns) t += kEncoderPeriodNs;
  for (; t <= to_ns; t += kEncoderPeriodNs) out.emplace_back(t, unit.mirror.At(t));
  return out;
}

// One frame: marker k (of ids[k]) pulses at start + k * kPulseNs and is imaged at the mirror
// angle of that instant, with Gaussian noise of noise_normalized per axis. Points behind the
// camera are left out.
inline FrameInput MakeFrame(const SyntheticUnit& unit,
                            std::uint64_t frame_seq,
                            std::int64_t start_ns,
                            const std::vector<int>& ids,
                            const std::vector<Eigen::Vector3d>& points,
                            double noise_normalized = 0.0,
                            std::mt19937* rng = nullptr) {
  FrameInput f;
  f.unit_id = unit.unit_id;
  f.frame_seq = frame_seq;
  f.t_exposure_start_ns = start_ns;
  f.t_exposure_end_ns = start_ns + static_cast<std::int64_t>(ids.size()) * kPulseNs;
  f.principal_distance_su = 7600.0;
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    MarkerObservation m;
    m.marker_id = ids[k];
    m.t_sample_ns = start_ns + static_cast<std::int64_t>(k) * kPulseNs + kPulseNs / 2;
    const auto n = photogrammetry::ProjectNormalizedChecked(
        calibration::VirtualCamera(unit.model, unit.mirror.At(m.t_sample_ns)), points[k]);
    if (!n) continue;
    m.normalized = *n;
    if (noise_normalized > 0.0 && rng != nullptr)
      m.normalized += noise_normalized * Eigen::Vector2d(gauss(*rng), gauss(*rng));
    m.usable = true;
    m.intensity = 15;
    f.markers.push_back(m);
  }
  return f;
}

// Two units 3 m apart looking along +y at a volume centred 4 m in front of them.
inline std::vector<SyntheticUnit> TwoUnits(double rate_rad_s = 0.0) {
  std::vector<SyntheticUnit> units(2);
  units[0].unit_id = 1;
  units[0].model = MakeUnit({0.0, 0.0, 0.8}, Eigen::Vector3d::UnitY());
  units[1].unit_id = 2;
  units[1].model = MakeUnit({3.0, 0.0, 0.8}, Eigen::Vector3d::UnitY());
  const Eigen::Vector3d centre(1.5, 4.0, 1.0);
  for (SyntheticUnit& u : units) {
    u.mirror.angle0_rad = AimAngle(u.model, centre);
    u.mirror.rate_rad_s = rate_rad_s;
  }
  return units;
}

// n units in pairs facing each other across the volume (y = 0 looking +y, y = 8 m looking
// -y), the pairs spread along x over 0-3 m, aimed at (1.5, 4, 1): every unit sees the volume
// round it, so a marker there has as many rays as there are units (the scale benchmarks).
inline std::vector<SyntheticUnit> UnitsFacingAcross(int n, double rate_rad_s = 0.0) {
  std::vector<SyntheticUnit> units;
  const Eigen::Vector3d centre(1.5, 4.0, 1.0);
  const int pairs = (n + 1) / 2;
  for (int i = 0; i < n; ++i) {
    SyntheticUnit u;
    u.unit_id = i + 1;
    const int pair = i / 2;
    const double x = pairs > 1 ? 3.0 * pair / (pairs - 1) : 0.0;
    // The second of a pair stands across from the first, at the other end of the x range.
    u.model = i % 2 == 0 ? MakeUnit({x, 0.0, 0.8}, Eigen::Vector3d::UnitY())
                         : MakeUnit({3.0 - x, 8.0, 0.8}, -Eigen::Vector3d::UnitY());
    u.mirror.angle0_rad = AimAngle(u.model, centre);
    u.mirror.rate_rad_s = rate_rad_s;
    units.push_back(u);
  }
  return units;
}

// n points in a 0.6 m cube round (1.5, 4, 1).
inline std::vector<Eigen::Vector3d> CloudPoints(int n, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i) out.emplace_back(1.5 + u(rng), 4.0 + u(rng), 1.0 + u(rng));
  return out;
}

}  // namespace lvt::tracker::testing
