// `lvt triangulate`: 3D marker positions from image observations of calibrated cameras, for
// researchers with their own cameras (docs/cli-triangulate.md). All maths is in
// lvt::photogrammetry; this file only reads CAMS.json and OBS.csv and writes POINTS.csv.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "command_registry.h"
#include "geometry/rotation.h"
#include "photogrammetry/camera_model.h"
#include "photogrammetry/triangulation.h"

namespace lvt::cli {
namespace {

using photogrammetry::Camera;

struct InputError {
  std::string message;
};

std::string CameraKey(const nlohmann::json& id) {
  if (id.is_string()) return id.get<std::string>();
  if (id.is_number_integer()) return std::to_string(id.get<std::int64_t>());
  throw InputError{"camera \"id\" must be a string or an integer"};
}

Eigen::Vector3d Vec3(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw InputError{where + " must be [x, y, z]"};
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) throw InputError{where + " must hold numbers"};
    v(i) = j[i].get<double>();
  }
  return v;
}

std::map<std::string, Camera> ReadCameras(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError{"cannot open cameras file " + path};
  nlohmann::json doc;
  try {
    in >> doc;
  } catch (const nlohmann::json::exception& e) {
    throw InputError{path + ": not valid JSON: " + e.what()};
  }
  if (!doc.is_array()) throw InputError{path + ": expected a list of cameras"};
  std::map<std::string, Camera> cams;
  for (size_t k = 0; k < doc.size(); ++k) {
    const nlohmann::json& c = doc[k];
    const std::string where = path + ": camera " + std::to_string(k);
    for (const char* key : {"id", "M", "x_oc", "d", "up"}) {
      if (!c.contains(key)) throw InputError{where + ": missing key \"" + key + "\""};
    }
    const std::string id = CameraKey(c["id"]);
    Camera cam;
    const nlohmann::json& m = c["M"];
    if (!m.is_array() || m.size() != 3) throw InputError{where + ": \"M\" must be 3 rows"};
    for (int r = 0; r < 3; ++r) cam.pose.M.row(r) = Vec3(m[r], where + ": \"M\" row").transpose();
    if (!geometry::IsOrthogonal(cam.pose.M, 1e-6)) {
      throw InputError{where + " (id " + id + "): \"M\" is not orthogonal (|M^T M - I| > 1e-6)"};
    }
    cam.pose.x_oc = Vec3(c["x_oc"], where + ": \"x_oc\"");
    if (!cam.pose.x_oc.allFinite()) throw InputError{where + ": \"x_oc\" not finite"};
    if (!c["d"].is_number() || !(c["d"].get<double>() > 0.0) ||
        !std::isfinite(c["d"].get<double>())) {
      throw InputError{where + ": \"d\" must be a positive number"};
    }
    cam.intrinsics.principal_distance_su = c["d"].get<double>();
    const nlohmann::json& up = c["up"];
    if (!up.is_array() || up.size() != 2 || !up[0].is_number() || !up[1].is_number()) {
      throw InputError{where + ": \"up\" must be [u_p, v_p]"};
    }
    cam.intrinsics.principal_point_su = {up[0].get<double>(), up[1].get<double>()};
    if (!cams.emplace(id, cam).second) throw InputError{where + ": duplicate id " + id};
  }
  return cams;
}

struct Observation {
  std::string camera;
  Eigen::Vector2d uv;
  int line;
};

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

double ParseNumber(const std::string& s, const std::string& where) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size()) throw InputError{where + ": not a number: \"" + s + "\""};
  return v;  // NaN/inf are parsed and then rejected by the triangulation as invalid rays
}

std::int64_t ParseInteger(const std::string& s, const std::string& where) {
  size_t used = 0;
  std::int64_t v = 0;
  try {
    v = std::stoll(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size()) throw InputError{where + ": not an integer: \"" + s + "\""};
  return v;
}

using Key = std::pair<std::int64_t, std::int64_t>;  // (frame, marker)

std::map<Key, std::vector<Observation>> ReadObservations(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError{"cannot open observations file " + path};
  std::string line;
  int line_no = 0;
  if (!std::getline(in, line)) throw InputError{path + ": empty"};
  ++line_no;
  const std::vector<std::string> header = SplitCsv(line);
  if (header != std::vector<std::string>{"frame", "marker", "camera", "u", "v"}) {
    throw InputError{path + ": header must be frame,marker,camera,u,v"};
  }
  std::map<Key, std::vector<Observation>> obs;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    const std::vector<std::string> f = SplitCsv(line);
    if (f.size() != 5) throw InputError{where + ": expected 5 fields"};
    const Key key{ParseInteger(f[0], where), ParseInteger(f[1], where)};
    obs[key].push_back({f[2], {ParseNumber(f[3], where), ParseNumber(f[4], where)}, line_no});
  }
  return obs;
}

int Run(const std::string& cams_path,
        const std::string& obs_path,
        const std::string& out_path,
        const photogrammetry::TriangulationOptions& options) {
  std::map<std::string, Camera> cams;
  std::map<Key, std::vector<Observation>> obs;
  try {
    cams = ReadCameras(cams_path);
    obs = ReadObservations(obs_path);
  } catch (const InputError& e) {
    std::cerr << "lvt triangulate: " << e.message << "\n";
    return 2;
  }
  std::ofstream out(out_path);
  if (!out) {
    std::cerr << "lvt triangulate: cannot write " << out_path << "\n";
    return 2;
  }
  out << "frame,marker,x,y,z,skew,n_rays\n" << std::setprecision(10);
  int written = 0, failed = 0, rejected_rays = 0;
  for (const auto& [key, list] : obs) {
    std::vector<photogrammetry::RayObservation> rays;
    bool unknown = false;
    for (const Observation& o : list) {
      const auto it = cams.find(o.camera);
      if (it == cams.end()) {
        std::cerr << obs_path << ":" << o.line << ": unknown camera " << o.camera << "\n";
        unknown = true;
        continue;
      }
      const Camera& c = it->second;
      rays.push_back({c.pose, photogrammetry::NormalizedFromRaw(c.intrinsics, o.uv), 1.0, o.line});
    }
    const photogrammetry::TriangulatedPoint p = photogrammetry::Triangulate(rays, options);
    rejected_rays += static_cast<int>(p.rays_rejected.size());
    if (!p.usable()) {
      ++failed;
      std::cerr << "frame " << key.first << " marker " << key.second << ": "
                << photogrammetry::ToString(p.status) << (unknown ? " (unknown camera)" : "")
                << "\n";
      continue;
    }
    out << key.first << "," << key.second << "," << p.x_o.x() << "," << p.x_o.y() << ","
        << p.x_o.z() << "," << p.skew_m << "," << p.n_rays() << "\n";
    ++written;
  }
  std::cerr << "lvt triangulate: " << written << " points written, " << failed
            << " not triangulated, " << rejected_rays << " rays rejected\n";
  return 0;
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
      ->capture_default_str();
  app.add_flag("--no-leave-one-out", *no_loo, "do not drop a bad ray when three or more agree");
  return [=] {
    lvt::photogrammetry::TriangulationOptions o = *options;
    o.leave_one_out = !*no_loo;
    return lvt::cli::Run(*cams, *obs, *out, o);
  };
});
