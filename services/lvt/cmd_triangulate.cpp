// `lvt triangulate`: 3D marker positions from image observations of calibrated cameras, for
// researchers with their own cameras (docs/cli-triangulate.md). All maths is in
// lvt::photogrammetry and the files are read (and checked) by io/triangulation_input.h; this
// file only joins the two, reports what was refused and writes POINTS.csv and the report.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "command_registry.h"
#include "io/text_fields.h"
#include "io/triangulation_input.h"
#include "photogrammetry/chi_square.h"
#include "photogrammetry/triangulation.h"
#include "runtime/number_option.h"

namespace lvt::cli {
namespace {

using photogrammetry::ConsistencyGate;

// Refusals printed per file; the rest are counted (a file of a million bad lines would bury
// the summary).
constexpr std::size_t kMaxPrintedErrors = 100;

struct TriangulateArgs {
  std::string cameras, observations, output, report;
  photogrammetry::TriangulationOptions options;
  std::optional<double> image_sigma;  // --image-sigma, units of u, v
  bool max_skew_given = false;
  bool gate_p_given = false;
  bool no_leave_one_out = false;
};

struct Inputs {
  io::CamerasById cameras;
  io::ImageObservationsResult observations;
  std::map<io::PointKey, std::vector<const io::ImageObservation*>> points;  // usable ones
};

// The cameras, then the observations; refusals printed. Empty (exit 2) when a file as a whole
// cannot be used.
std::optional<Inputs> ReadInputs(const TriangulateArgs& args) {
  const io::TriangulationCamerasResult cams_read = io::ReadTriangulationCameras(args.cameras);
  if (!cams_read.usable()) {
    for (std::size_t i = 0; i < cams_read.errors.size() && i < kMaxPrintedErrors; ++i)
      std::cerr << "lvt triangulate: " << cams_read.errors[i].ToString() << "\n";
    std::cerr << "lvt triangulate: " << args.cameras << ": " << cams_read.errors.size()
              << " error(s); no camera used, nothing written\n";
    return std::nullopt;
  }
  Inputs in;
  for (const io::TriangulationCamera& c : cams_read.cameras) in.cameras.emplace(c.id, c);
  in.observations = io::ReadImageObservations(args.observations, in.cameras);
  const io::ImageObservationsResult& obs = in.observations;
  if (!obs.usable()) {
    std::cerr << "lvt triangulate: " << obs.status.ToString() << "; nothing written\n";
    return std::nullopt;
  }
  for (std::size_t i = 0; i < obs.refused_lines.size() && i < kMaxPrintedErrors; ++i)
    std::cerr << "lvt triangulate: " << obs.refused_lines[i].error.ToString() << "\n";
  if (obs.refused_lines.size() > kMaxPrintedErrors) {
    std::cerr << "lvt triangulate: " << args.observations << ": "
              << obs.refused_lines.size() - kMaxPrintedErrors << " more refused lines\n";
  }
  for (const io::ImageObservation& o : obs.observations) {
    if (obs.refused_points.count({o.frame, o.marker}) == 0)
      in.points[{o.frame, o.marker}].push_back(&o);
  }
  // Each refused point once, with the lines that refused it: the lines are grouped in one
  // pass, so a file of a million bad lines costs one walk, not one per printed point.
  std::map<io::PointKey, std::string> lines_of;
  for (const io::RefusedObservation& r : obs.refused_lines) {
    if (!r.has_point) continue;
    std::string& lines = lines_of[r.point];
    lines += (lines.empty() ? "" : ", ") + std::to_string(r.error.line);
  }
  std::size_t printed = 0;
  for (const io::PointKey& key : obs.refused_points) {
    if (++printed > kMaxPrintedErrors) break;
    std::cerr << "frame " << key.first << " marker " << key.second << ": refused ("
              << args.observations << " line " << lines_of[key] << ")\n";
  }
  return in;
}

// The noise gate needs an absolute noise: --image-sigma or a sigma column, not both; and it
// replaces the skew gate, so --max-skew beside it is a contradiction. Empty when consistent.
std::string GateConflict(const TriangulateArgs& args, io::ObservationUncertainty column) {
  const bool sigma_column = column == io::ObservationUncertainty::kSigma;
  if (sigma_column && args.image_sigma)
    return args.observations +
           " has a sigma column, which gives each observation's noise: leave out --image-sigma "
           "(or give a weight column with --image-sigma)";
  if (sigma_column && args.max_skew_given)
    return args.observations +
           " has a sigma column, so the noise gate is used: leave out --max-skew (or drop the "
           "column to gate on skew)";
  if (args.gate_p_given && !sigma_column && !args.image_sigma)
    return "--gate-p is the noise gate's and needs the image noise: give --image-sigma S or a "
           "sigma column in " +
           args.observations;
  return {};
}

// The ray of one observation. With the noise gate its weight is absolute, 1 / sigma^2 in
// normalised units (sigma from the column, or --image-sigma over sqrt(weight)); with the skew
// gate it is the weight column as given (relative, normalised units).
photogrammetry::RayObservation RayOf(const io::ImageObservation& o,
                                     const io::TriangulationCamera& camera,
                                     const TriangulateArgs& args,
                                     bool noise_gate) {
  double weight = o.weight;
  if (noise_gate) {
    const double sigma_uv = o.sigma > 0.0 ? o.sigma : *args.image_sigma / std::sqrt(o.weight);
    const double sigma = sigma_uv / camera.UnitsPerNormalized(o.normalized);
    weight = 1.0 / (sigma * sigma);
  }
  return {camera.camera.pose, o.normalized, weight, o.line};
}

struct Tally {
  int written = 0, rejected_rays = 0;
  std::map<std::string, int> failed;  // by reason
  std::map<std::string, int> dropped_by_camera;
  std::vector<double> reprojection_rms;  // of the written points
};

// POINTS.csv and the tally. False when the output cannot be written.
bool TriangulateAll(const Inputs& in, const TriangulateArgs& args, bool noise_gate, Tally& tally) {
  std::ofstream out(args.output);
  if (!out) {
    std::cerr << "lvt triangulate: cannot write " << args.output << "\n";
    return false;
  }
  out << "frame,marker,x,y,z,skew,n_rays,reprojection_rms,chi_square,dropped_cameras\n"
      << std::setprecision(10);
  for (const auto& [key, list] : in.points) {
    std::vector<photogrammetry::RayObservation> rays;
    for (const io::ImageObservation* o : list)
      rays.push_back(RayOf(*o, in.cameras.at(o->camera), args, noise_gate));
    const photogrammetry::TriangulatedPoint p = photogrammetry::Triangulate(rays, args.options);
    std::string dropped;
    for (int i : p.rays_rejected) {
      dropped += (dropped.empty() ? "" : ";") + list[i]->camera;
      ++tally.dropped_by_camera[list[i]->camera];
    }
    tally.rejected_rays += static_cast<int>(p.rays_rejected.size());
    if (!p.usable()) {
      const std::string reason(photogrammetry::ToString(p.status));
      ++tally.failed[reason];
      std::cerr << "frame " << key.first << " marker " << key.second << ": " << reason;
      if (p.status == photogrammetry::PointStatus::kResidualTooLarge)
        std::cerr << " (chi-square " << p.chi_square << " > "
                  << photogrammetry::ChiSquareQuantile(args.options.false_alarm_probability,
                                                       p.chi_square_dof)
                  << " for " << p.chi_square_dof << " dof)";
      std::cerr << "\n";
      continue;
    }
    // In the input's units: each camera's residual times its units per normalised unit.
    double sum = 0.0;
    for (int i : p.rays_used) {
      const double scale = in.cameras.at(list[i]->camera).UnitsPerNormalized(list[i]->normalized);
      sum += (scale * photogrammetry::ReprojectionResidual(rays[i], p.x_o)).squaredNorm();
    }
    const double rms = std::sqrt(sum / p.n_rays());
    tally.reprojection_rms.push_back(rms);
    out << key.first << "," << key.second << "," << p.x_o.x() << "," << p.x_o.y() << ","
        << p.x_o.z() << "," << p.skew_m << "," << p.n_rays() << "," << rms << ",";
    if (noise_gate) out << p.chi_square;
    out << "," << dropped << "\n";
    ++tally.written;
  }
  out.flush();
  if (!out) std::cerr << "lvt triangulate: write to " << args.output << " failed\n";
  return static_cast<bool>(out);
}

nlohmann::ordered_json ReportJson(const Inputs& in,
                                  const TriangulateArgs& args,
                                  bool noise_gate,
                                  Tally& tally) {
  nlohmann::ordered_json j;
  j["cameras"] = in.cameras.size();
  j["observations"] = in.observations.observations.size();
  if (noise_gate) {
    j["gate"] = {{"kind", "chi-square of reprojection residuals"},
                 {"false_alarm_probability", args.options.false_alarm_probability},
                 {"noise", args.image_sigma ? "image_sigma" : "sigma column"}};
    if (args.image_sigma) j["gate"]["image_sigma"] = *args.image_sigma;
  } else {
    j["gate"] = {{"kind", "normalised skew"}, {"max_skew", args.options.max_skew_normalized}};
  }
  j["leave_one_out"] = args.options.leave_one_out;
  j["min_rays_after_rejection"] = args.options.min_rays_after_rejection;
  j["points_written"] = tally.written;
  j["not_triangulated"] = tally.failed;
  j["rays_rejected"] = tally.rejected_rays;
  j["rays_rejected_by_camera"] = tally.dropped_by_camera;
  j["points_refused"] = in.observations.refused_points.size();
  j["bad_lines"] = in.observations.refused_lines.size();
  std::vector<double>& rms = tally.reprojection_rms;
  if (!rms.empty()) {
    std::sort(rms.begin(), rms.end());
    j["reprojection_rms_median"] = rms[rms.size() / 2];
    j["reprojection_rms_p95"] = rms[std::min(rms.size() - 1, rms.size() * 95 / 100)];
  }
  j["output"] = args.output;
  return j;
}

int Run(const TriangulateArgs& args) {
  const std::optional<Inputs> in = ReadInputs(args);
  if (!in) return 2;
  if (const std::string conflict = GateConflict(args, in->observations.uncertainty);
      !conflict.empty()) {
    std::cerr << "lvt triangulate: " << conflict << "; nothing written\n";
    return 2;
  }
  TriangulateArgs run = args;
  const bool noise_gate =
      args.image_sigma || in->observations.uncertainty == io::ObservationUncertainty::kSigma;
  if (noise_gate) run.options.gate = ConsistencyGate::kChiSquare;
  Tally tally;
  if (!TriangulateAll(*in, run, noise_gate, tally)) return 2;
  int failed = 0;
  for (const auto& [reason, n] : tally.failed) failed += n;
  const std::size_t refused_lines = in->observations.refused_lines.size();
  std::cerr << "lvt triangulate: " << tally.written << " points written, " << failed
            << " not triangulated, " << tally.rejected_rays << " rays rejected, "
            << in->observations.refused_points.size() << " points refused (" << refused_lines
            << " bad lines); gate: "
            << (noise_gate
                    ? "chi-square at p " + std::to_string(run.options.false_alarm_probability)
                    : "normalised skew " + std::to_string(run.options.max_skew_normalized))
            << "\n";
  if (!args.report.empty()) {
    const io::IoStatus wrote =
        io::WriteWholeFile(args.report, ReportJson(*in, run, noise_gate, tally).dump(2) + "\n");
    if (!wrote.ok) {
      std::cerr << "lvt triangulate: " << wrote.ToString() << "\n";
      return 2;
    }
  }
  // 3: the output holds every good point, but input lines were refused (a script must not
  // mistake a partly bad file for a clean run).
  return refused_lines > 0 ? 3 : 0;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(triangulate, [](CLI::App& app) {
  app.description("3D points from image observations of calibrated cameras (thesis eqs 2.20-2.27)");
  auto args = std::make_shared<lvt::cli::TriangulateArgs>();
  auto image_sigma = std::make_shared<double>(0.0);
  app.add_option("--cameras",
                 args->cameras,
                 "CAMS.json: [{id, M, x_oc, d, up}] (x_c = M (x_o - x_oc)) or OpenCV's "
                 "[{id, K, dist, rvec, tvec}]")
      ->required();
  app.add_option("--observations",
                 args->observations,
                 "OBS.csv with header frame,marker,camera,u,v[,weight|,sigma]")
      ->required();
  app.add_option("--output",
                 args->output,
                 "POINTS.csv: frame,marker,x,y,z,skew,n_rays,reprojection_rms,chi_square,"
                 "dropped_cameras")
      ->required();
  app.add_option("--report", args->report, "a JSON summary of the run");
  auto* max_skew =
      app.add_option("--max-skew",
                     args->options.max_skew_normalized,
                     "skew gate: largest normalised skew (skew / mean range of the worst pair)")
          ->capture_default_str()
          ->check(lvt::runtime::NumberIn(
              0.0,
              1.0,
              "give the largest normalised skew to accept, e.g. the default 0.0015 (~11 SU at "
              "d = 7643 SU; docs/cli-triangulate.md)",
              true));
  auto* sigma =
      app.add_option("--image-sigma",
                     *image_sigma,
                     "noise gate: standard deviation of u and v in their units (a "
                     "weight column divides it by sqrt(weight))")
          ->check(lvt::runtime::NumberIn(
              0.0, 1e7, "give the image noise in the units of u, v, e.g. 0.5 (pixels)", true));
  sigma->excludes(max_skew);
  auto* gate_p =
      app.add_option("--gate-p",
                     args->options.false_alarm_probability,
                     "noise gate: probability of refusing a point whose residuals are noise")
          ->capture_default_str()
          ->check(lvt::runtime::NumberIn(
              0.0, 0.5, "give a false-alarm probability, e.g. the default 0.001", true));
  app.add_option("--min-rays-after-rejection",
                 args->options.min_rays_after_rejection,
                 "leave-one-out keeps at least this many rays (2 accepts two-ray points, whose "
                 "error along the epipolar line cannot be seen)")
      ->capture_default_str()
      ->check(lvt::runtime::IntegerIn(
          2, 1000, "give the fewest rays a point may keep, e.g. the default 3 (or 2)"));
  app.add_flag("--no-leave-one-out", args->no_leave_one_out, "do not drop a bad ray");
  return [=] {
    lvt::cli::TriangulateArgs a = *args;
    a.options.leave_one_out = !a.no_leave_one_out;
    a.max_skew_given = max_skew->count() > 0;
    a.gate_p_given = gate_p->count() > 0;
    if (sigma->count() > 0) a.image_sigma = *image_sigma;
    return lvt::cli::Run(a);
  };
});
