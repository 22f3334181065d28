#include "sim/calibration_run.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "sim/random.h"

namespace lvt::sim {
namespace {

constexpr double kPi = std::numbers::pi;

double WrapPi(double a) { return std::remainder(a, 2.0 * kPi); }

struct Accumulator {
  double su = 0, sv = 0, suu = 0, svv = 0, si = 0;
  int n = 0;
  void Add(const RawPoint& p) {
    const double u = p.u_su, v = p.v_su;
    su += u;
    sv += v;
    suu += u * u;
    svv += v * v;
    si += p.intensity;
    ++n;
  }
  AveragedImage Result() const {
    AveragedImage a;
    a.samples = n;
    if (n == 0) return a;
    a.mean_su = {su / n, sv / n};
    if (n > 1) {
      const double vu = std::max(0.0, (suu - su * su / n) / (n - 1));
      const double vv = std::max(0.0, (svv - sv * sv / n) / (n - 1));
      a.std_su = {std::sqrt(vu), std::sqrt(vv)};
    }
    a.intensity = si / n;
    return a;
  }
};

// Brings every mirror to its target with a proportional loop on the encoder plus dead-band
// compensation (figure 6.2's outer loop), then lets it come to rest.
void DriveMirrors(Lab& lab, const std::map<int, double>& target_rad) {
  const std::int64_t tick_ns = 1000000;  // 1 kHz control, as the MCC
  for (int tick = 0; tick < 4000; ++tick) {
    bool all_there = true;
    for (const auto& [unit_id, target] : target_rad) {
      const auto& encoder = lab.unit(unit_id).spec().encoder;
      const double counts_to_rad = 2.0 * kPi / static_cast<double>(encoder.counts_per_rev);
      const double measured =
          static_cast<double>(lab.ReadEncoder(unit_id, lab.now_ns()).count) * counts_to_rad;
      const double error = target - measured;
      double command = 0.0;
      // At rest within three encoder counts of the target: the resolution of this unit's
      // own encoder, not of a typical one.
      if (std::abs(error) > 3.0 * counts_to_rad) {
        all_there = false;
        command = std::clamp(10.0 * error, -4.0, 4.0) + std::copysign(0.02, error);
      }
      lab.CommandServoVelocity(unit_id, command);
    }
    lab.Step(lab.now_ns() + tick_ns);
    if (all_there && tick > 10) break;
  }
  for (const auto& entry : target_rad) lab.CommandServoVelocity(entry.first, 0.0);
  lab.Step(lab.now_ns() + 100000000);  // 0.1 s to settle
}

}  // namespace

double AimAngle(const MirrorUnit& unit, const Eigen::Vector3d& target_m) {
  const Eigen::Vector3d d = target_m - unit.axis_point_m();
  return WrapPi(std::atan2(d.y(), d.x()) - unit.spec().look_azimuth_rad);
}

std::vector<PlacementSpec> DefaultPlacements(const LabSpec& spec) {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const UnitSpec& u : spec.units) centroid += u.camera_centre_m.head<2>();
  centroid /= static_cast<double>(spec.units.size());
  const Eigen::Vector2d lo = spec.subject.area_min_m;
  const Eigen::Vector2d hi = spec.subject.area_max_m;
  const Eigen::Vector2d size = hi - lo;
  const std::vector<Eigen::Vector2d> fractions = {
      {0.3, 0.3}, {0.5, 0.5}, {0.7, 0.3}, {0.35, 0.75}, {0.65, 0.75}};
  std::vector<PlacementSpec> placements;
  for (const Eigen::Vector2d& f : fractions) {
    PlacementSpec p;
    p.position_m = lo + f.cwiseProduct(size);
    const Eigen::Vector2d to_units = centroid - p.position_m;
    p.yaw_rad = std::atan2(to_units.y(), to_units.x());
    placements.push_back(p);
  }
  return placements;
}

namespace {

// The plotter run of 4.2.1: every unit, every distance, every node of the grid, averaged over
// `frames` frames (nodes seen in fewer than `min_samples` are left out).
void RunPlotter(Lab& lab, int frames, int min_samples, CalibrationRun& run) {
  const LabSpec& spec = lab.spec();
  const int n = spec.plotter.grid_nodes;
  for (int unit_id : lab.unit_ids()) {
    const std::int64_t period = lab.frame_period_ns(unit_id);
    for (std::size_t d = 0; d < spec.plotter.distances_m.size(); ++d) {
      const double distance = spec.plotter.distances_m[d];
      lab.MountPlotter(unit_id, static_cast<int>(d));
      // The operator lays the grid over the nominal 30 deg field (6.1.1).
      const double half = spec.plotter.coverage * distance * std::tan(15.0 * kPi / 180.0);
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector2d target(-half + 2.0 * half * i / (n - 1),
                                       -half + 2.0 * half * j / (n - 1));
          lab.MovePlotter(target);
          Accumulator acc;
          // No servo moves during the plotter run, so frames need not advance the physics;
          // their own times keep every sample's noise independent.
          const std::int64_t base =
              lab.now_ns() + (static_cast<std::int64_t>(j * n + i) * frames) * period;
          for (int f = 0; f < frames; ++f) {
            const CameraFrame frame = lab.CaptureFrame(unit_id, base + f * period);
            for (const RawPoint& p : frame.points) {
              if (p.marker_id == Lab::kPlotterMarkerId) acc.Add(p);
            }
          }
          if (acc.n < min_samples) continue;
          PlotterRecord record;
          record.unit_id = unit_id;
          record.distance_index = static_cast<int>(d);
          record.nominal_distance_m = distance;
          record.node_i = i;
          record.node_j = j;
          record.target_m = target;
          record.image = acc.Result();
          run.plotter.push_back(record);
        }
      }
      lab.RemovePlotter();
    }
  }
}

// The intensity run of 3.3.1 on the first plotter distance: a coarser grid of the same
// coverage, each position read through every filter. The frames continue the plotter run's
// time line so that their noise is independent of it.
void RunPlotterFilter(Lab& lab, int frames, int min_samples, CalibrationRun& run) {
  const LabSpec& spec = lab.spec();
  const int n = spec.plotter.filter_grid_nodes;
  const std::vector<double>& filters = spec.plotter.filter_transmissions;
  if (filters.empty() || spec.plotter.distances_m.empty()) return;
  for (int unit_id : lab.unit_ids()) {
    const std::int64_t period = lab.frame_period_ns(unit_id);
    const double distance = spec.plotter.distances_m.front();
    lab.MountPlotter(unit_id, 0);
    const double half = spec.plotter.coverage * distance * std::tan(15.0 * kPi / 180.0);
    std::int64_t base = lab.now_ns() + (std::int64_t{1} << 40);  // after any plotter-run frame
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d target(-half + 2.0 * half * i / (n - 1),
                                     -half + 2.0 * half * j / (n - 1));
        lab.MovePlotter(target);
        for (std::size_t f = 0; f < filters.size(); ++f) {
          lab.SetPlotterFilter(filters[f]);
          Accumulator acc;
          for (int k = 0; k < frames; ++k, base += period) {
            for (const RawPoint& p : lab.CaptureFrame(unit_id, base).points)
              if (p.marker_id == Lab::kPlotterMarkerId) acc.Add(p);
          }
          if (acc.n < min_samples) continue;
          PlotterFilterRecord record;
          record.unit_id = unit_id;
          record.node_i = i;
          record.node_j = j;
          record.target_m = target;
          record.filter_index = static_cast<int>(f);
          record.transmission = filters[f];
          record.image = acc.Result();
          run.plotter_filter.push_back(record);
        }
      }
    }
    lab.RemovePlotter();
  }
}

// The lab engineer's measured distances between structure markers, with their error.
void MeasureStructureDistances(Lab& lab, CalibrationRun& run) {
  const LabSpec& spec = lab.spec();
  // Measured before the run; the cameras never see the structure's scale.
  const std::vector<Eigen::Vector3d>& centres = lab.structure().emission_centres();
  for (const auto& [a, b] : spec.calibration.measured_distances) {
    if (a == b || a < 1 || b < 1 || a > static_cast<int>(centres.size()) ||
        b > static_cast<int>(centres.size()))
      continue;  // spec_toml refuses these; a spec built in code may not
    const double error =
        spec.calibration.distance_std_m * StandardNormal(HashKeys(spec.seed,
                                                                  Stream::kDistanceMeasurement,
                                                                  static_cast<std::uint64_t>(a),
                                                                  static_cast<std::uint64_t>(b)));
    run.distances.push_back(
        {a,
         b,
         (centres[static_cast<std::size_t>(a - 1)] - centres[static_cast<std::size_t>(b - 1)])
                 .norm() +
             error,
         spec.calibration.distance_std_m});
  }
}

// One observation of the structure by every unit: mirrors aimed `offset` beside `centre`,
// `frames` frames averaged per marker, the encoder count averaged with them.
void ObserveStructure(Lab& lab,
                      const Eigen::Vector3d& centre,
                      double offset,
                      int placement,
                      std::int64_t step,
                      int frames,
                      int min_samples,
                      CalibrationRun& run) {
  std::map<int, double> targets;
  for (int unit_id : lab.unit_ids()) {
    targets[unit_id] = AimAngle(lab.unit(unit_id), centre) + offset;
  }
  DriveMirrors(lab, targets);
  std::map<int, std::map<int, Accumulator>> per_unit;
  std::map<int, double> encoder_sum;
  const std::int64_t period = lab.frame_period_ns(lab.unit_ids().front());
  const std::int64_t start = lab.now_ns();
  for (int f = 0; f < frames; ++f) {
    const std::int64_t t = start + f * period;
    lab.Step(t + period);
    for (int unit_id : lab.unit_ids()) {
      const CameraFrame frame = lab.CaptureFrame(unit_id, t);
      // The count the sync interrupt latched for the frame (appendix C), as the thesis read it.
      encoder_sum[unit_id] += static_cast<double>(frame.sync_encoder.count);
      for (const RawPoint& point : frame.points) per_unit[unit_id][point.marker_id].Add(point);
    }
  }
  for (int unit_id : lab.unit_ids()) {
    const std::int64_t count =
        static_cast<std::int64_t>(std::llround(encoder_sum[unit_id] / frames));
    for (const auto& [marker_id, acc] : per_unit[unit_id]) {
      if (acc.n < min_samples) continue;
      LvtRecord record;
      record.unit_id = unit_id;
      record.placement = placement;
      record.table_step = step;
      record.encoder_count = count;
      record.marker_index = marker_id - Lab::kStructureFirstId + 1;
      record.image = acc.Result();
      run.lvt.push_back(record);
    }
  }
}

// The LVT run of 6.2.2: the structure at each placement and table step, the mirrors at each
// offset from aiming at it.
void RunStructure(Lab& lab, int frames, int min_samples, CalibrationRun& run) {
  const LabSpec& spec = lab.spec();
  MeasureStructureDistances(lab, run);
  std::vector<PlacementSpec> placements = spec.calibration.placements;
  if (placements.empty()) placements = DefaultPlacements(spec);
  for (std::size_t p = 0; p < placements.size(); ++p) {
    lab.PlaceStructure(placements[p].position_m, placements[p].yaw_rad);
    PlacementRecord truth;
    truth.placement = static_cast<int>(p);
    truth.global_from_structure_rotation = lab.structure().RotationAtZero();
    truth.global_from_structure_translation_m = lab.structure().Origin();
    truth.table_axis_direction = lab.structure().TableAxis();
    run.placements.push_back(truth);
    for (std::int64_t step : spec.calibration.table_steps) {
      lab.SetTableStep(step);
      // Aim at the centroid of the markers as placed.
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      const SceneState scene = lab.SceneAt(lab.now_ns());
      for (const LightSource& s : scene.sources) centre += s.position_m;
      if (!scene.sources.empty()) centre /= static_cast<double>(scene.sources.size());
      for (double offset : spec.calibration.mirror_offsets_rad) {
        ObserveStructure(lab, centre, offset, static_cast<int>(p), step, frames, min_samples, run);
      }
    }
  }
  lab.RemoveStructure();
}

}  // namespace

CalibrationRun RunCalibration(Lab& lab, const CalibrationRunOptions& options) {
  const LabSpec& spec = lab.spec();
  CalibrationRun run;
  const int frames = spec.calibration.frames_per_observation;
  run.frames_per_observation = frames;
  const int min_samples =
      std::max(1, static_cast<int>(std::ceil(options.min_detected_fraction * frames)));
  lab.EnableSubject(false);
  lab.RemoveStructure();
  lab.CoverFloor(spec.calibration.floor_covered);

  if (options.plotter) RunPlotter(lab, frames, min_samples, run);
  if (options.plotter && options.plotter_filter) RunPlotterFilter(lab, frames, min_samples, run);
  if (options.lvt) RunStructure(lab, frames, min_samples, run);
  lab.CoverFloor(false);
  return run;
}

}  // namespace lvt::sim
