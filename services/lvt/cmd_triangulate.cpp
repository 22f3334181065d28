// `lvt triangulate`: 3D marker positions from image observations of calibrated cameras, for
// researchers with their own cameras (docs/cli-triangulate.md). All maths is in
// lvt::photogrammetry and the files are read (and checked) by io/triangulation_input.h; this
// file only joins the two, reports what was refused and writes POINTS.csv.
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "command_registry.h"
#include "io/triangulation_input.h"
#include "photogrammetry/camera_model.h"
#include "photogrammetry/triangulation.h"
#include "runtime/number_option.h"

namespace lvt::cli {
namespace {

using photogrammetry::Camera;

// Refusals printed per file; the rest are counted (a file of a million bad lines would bury
// the summary).
constexpr std::size_t kMaxPrintedErrors = 100;

int Run(const std::string& cams_path,
        const std::string& obs_path,
        const std::string& out_path,
        const photogrammetry::TriangulationOptions& options) {
  const io::TriangulationCamerasResult cams_read = io::ReadTriangulationCameras(cams_path);
  if (!cams_read.usable()) {
    for (std::size_t i = 0; i < cams_read.errors.size() && i < kMaxPrintedErrors; ++i)
      std::cerr << "lvt triangulate: " << cams_read.errors[i].ToString() << "\n";
    std::cerr << "lvt triangulate: " << cams_path << ": " << cams_read.errors.size()
              << " error(s); no camera used, nothing written\n";
    return 2;
  }
  std::map<std::string, Camera> cams;
  std::map<std::string, photogrammetry::CameraIntrinsics> intrinsics;
  for (const io::TriangulationCamera& c : cams_read.cameras) {
    cams.emplace(c.id, c.camera);
    intrinsics.emplace(c.id, c.camera.intrinsics);
  }
  const io::ImageObservationsResult obs_read = io::ReadImageObservations(obs_path, intrinsics);
  if (!obs_read.usable()) {
    std::cerr << "lvt triangulate: " << obs_read.status.ToString() << "; nothing written\n";
    return 2;
  }
  for (std::size_t i = 0; i < obs_read.refused_lines.size() && i < kMaxPrintedErrors; ++i)
    std::cerr << "lvt triangulate: " << obs_read.refused_lines[i].error.ToString() << "\n";
  if (obs_read.refused_lines.size() > kMaxPrintedErrors) {
    std::cerr << "lvt triangulate: " << obs_path << ": "
              << obs_read.refused_lines.size() - kMaxPrintedErrors << " more refused lines\n";
  }
  std::map<io::PointKey, std::vector<const io::ImageObservation*>> points;
  for (const io::ImageObservation& o : obs_read.observations) {
    if (obs_read.refused_points.count({o.frame, o.marker}) == 0)
      points[{o.frame, o.marker}].push_back(&o);
  }
  // Each refused point once, with the lines that refused it: the lines are grouped in one
  // pass, so a file of a million bad lines costs one walk, not one per printed point.
  std::map<io::PointKey, std::string> lines_of;
  for (const io::RefusedObservation& r : obs_read.refused_lines) {
    if (!r.has_point) continue;
    std::string& lines = lines_of[r.point];
    lines += (lines.empty() ? "" : ", ") + std::to_string(r.error.line);
  }
  std::size_t printed = 0;
  for (const io::PointKey& key : obs_read.refused_points) {
    if (++printed > kMaxPrintedErrors) break;
    std::cerr << "frame " << key.first << " marker " << key.second << ": refused (" << obs_path
              << " line " << lines_of[key] << ")\n";
  }

  std::ofstream out(out_path);
  if (!out) {
    std::cerr << "lvt triangulate: cannot write " << out_path << "\n";
    return 2;
  }
  out << "frame,marker,x,y,z,skew,n_rays\n" << std::setprecision(10);
  int written = 0, failed = 0, rejected_rays = 0;
  for (const auto& [key, list] : points) {
    std::vector<photogrammetry::RayObservation> rays;
    for (const io::ImageObservation* o : list) {
      const Camera& c = cams.at(o->camera);
      rays.push_back(
          {c.pose, photogrammetry::NormalizedFromRaw(c.intrinsics, o->uv), 1.0, o->line});
    }
    const photogrammetry::TriangulatedPoint p = photogrammetry::Triangulate(rays, options);
    rejected_rays += static_cast<int>(p.rays_rejected.size());
    if (!p.usable()) {
      ++failed;
      std::cerr << "frame " << key.first << " marker " << key.second << ": "
                << photogrammetry::ToString(p.status) << "\n";
      continue;
    }
    out << key.first << "," << key.second << "," << p.x_o.x() << "," << p.x_o.y() << ","
        << p.x_o.z() << "," << p.skew_m << "," << p.n_rays() << "\n";
    ++written;
  }
  out.flush();
  if (!out) {
    std::cerr << "lvt triangulate: write to " << out_path << " failed\n";
    return 2;
  }
  const std::size_t refused_lines = obs_read.refused_lines.size();
  std::cerr << "lvt triangulate: " << written << " points written, " << failed
            << " not triangulated, " << rejected_rays << " rays rejected, "
            << obs_read.refused_points.size() << " points refused (" << refused_lines
            << " bad lines)\n";
  // 3: the output holds every good point, but input lines were refused (a script must not
  // mistake a partly bad file for a clean run).
  return refused_lines > 0 ? 3 : 0;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(triangulate, [](CLI::App& app) {
  app.description("3D points from image observations of calibrated cameras (thesis eqs 2.20-2.27)");
  auto cams = std::make_shared<std::string>();
  auto obs = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto options = std::make_shared<lvt::photogrammetry::TriangulationOptions>();
  auto no_loo = std::make_shared<bool>(false);
  app.add_option("--cameras", *cams, "CAMS.json: [{id, M, x_oc, d, up}], x_c = M (x_o - x_oc)")
      ->required();
  app.add_option("--observations", *obs, "OBS.csv with header frame,marker,camera,u,v")->required();
  app.add_option("--output", *out, "POINTS.csv: frame,marker,x,y,z,skew,n_rays")->required();
  app.add_option("--max-skew",
                 options->max_skew_normalized,
                 "largest accepted normalised skew: skew / mean range of the worst pair of rays")
      ->capture_default_str()
      ->check(lvt::runtime::NumberIn(
          0.0,
          1.0,
          "give the largest normalised skew to accept, e.g. the default 0.0015 (~11 SU at "
          "d = 7643 SU; docs/cli-triangulate.md)",
          true));
  app.add_flag("--no-leave-one-out", *no_loo, "do not drop a bad ray when three or more agree");
  return [=] {
    lvt::photogrammetry::TriangulationOptions o = *options;
    o.leave_one_out = !*no_loo;
    return lvt::cli::Run(*cams, *obs, *out, o);
  };
});
