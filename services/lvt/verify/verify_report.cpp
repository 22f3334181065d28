#include "verify/verify_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace lvt::cli {
namespace {

using nlohmann::json;
constexpr double kDeg = 180.0 / std::numbers::pi;

// Mean |e| (norm), max |e| and mean |e_i| per axis of the valid positions' errors, scaled.
json ErrorFigures(const std::vector<Eigen::Vector3d>& errors,
                  double scale,
                  const std::string& unit) {
  if (errors.empty()) return nullptr;
  double sum = 0.0, max = 0.0;
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& e : errors) {
    sum += scale * e.norm();
    max = std::max(max, scale * e.norm());
    axis += scale * e.cwiseAbs();
  }
  const double n = static_cast<double>(errors.size());
  return {{"mean_abs_error_" + unit, sum / n},
          {"max_abs_error_" + unit, max},
          {"mean_abs_error_" + unit + "_axis",
           {{"x", axis.x() / n}, {"y", axis.y() / n}, {"z", axis.z() / n}}}};
}

json Side(const std::vector<PositionScore>& positions, bool true_calibration) {
  std::vector<Eigen::Vector3d> position, orientation;
  for (const PositionScore& p : positions) {
    if (true_calibration ? !p.true_valid : !p.valid) continue;
    position.push_back(true_calibration ? p.true_position_error_m : p.position_error_m);
    orientation.push_back(true_calibration ? p.true_orientation_error_rad
                                           : p.orientation_error_rad);
  }
  json side = {{"positions_scored", position.size()}};
  const json pos = ErrorFigures(position, 1000.0, "mm");
  const json ori = ErrorFigures(orientation, kDeg, "deg");
  if (pos.is_null()) return side;
  side["mean_abs_error_mm"] = pos["mean_abs_error_mm"];
  side["max_abs_error_mm"] = pos["max_abs_error_mm"];
  side["mean_abs_error_mm_axis"] = pos["mean_abs_error_mm_axis"];
  side["orientation_mean_error_deg"] = ori["mean_abs_error_deg_axis"];
  side["orientation_mean_error_angle_deg"] = ori["mean_abs_error_deg"];
  side["orientation_max_error_angle_deg"] = ori["max_abs_error_deg"];
  return side;
}

double Ratio(const json& a, const json& b, const std::string& key) {
  if (!a.contains(key) || !b.contains(key)) return std::nan("");
  const double d = b[key].get<double>();
  return d > 0.0 ? a[key].get<double>() / d : std::nan("");
}

// Diverging colour for v in [-1, 1]: blue through white to red.
std::string Colour(double v) {
  v = std::clamp(v, -1.0, 1.0);
  const auto mix = [](double a, double b, double t) {
    return static_cast<int>(std::lround(a + (b - a) * t));
  };
  int r, g, b;
  if (v < 0.0) {
    r = mix(255, 33, -v), g = mix(255, 102, -v), b = mix(255, 172, -v);
  } else {
    r = mix(255, 178, v), g = mix(255, 24, v), b = mix(255, 43, v);
  }
  char text[8];
  std::snprintf(text, sizeof(text), "#%02x%02x%02x", r, g, b);
  return text;
}

std::string Fixed(double v, int digits) {
  if (std::abs(v) < 0.5 * std::pow(10.0, -digits)) v = 0.0;  // no "-0"
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(digits);
  out << v;
  return out.str();
}

struct MapSpec {
  std::string file, title, unit;
  double scale;
  int axis;
  bool orientation;
};

void WriteMap(const MapSpec& m,
              const VerifyFacts& facts,
              const std::vector<PositionScore>& positions,
              const std::filesystem::path& path) {
  // The floor in metres, framed round the positions and the units.
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const PositionScore& p : positions) lo = lo.cwiseMin(p.floor_m), hi = hi.cwiseMax(p.floor_m);
  for (const Eigen::Vector2d& u : facts.units_m) lo = lo.cwiseMin(u), hi = hi.cwiseMax(u);
  lo -= Eigen::Vector2d(0.5, 0.5);
  hi += Eigen::Vector2d(0.5, 0.5);
  const double px_per_m = 100.0, left = 60.0, top = 50.0;
  const double width = (hi.x() - lo.x()) * px_per_m, height = (hi.y() - lo.y()) * px_per_m;
  const auto X = [&](double x) { return left + (x - lo.x()) * px_per_m; };
  const auto Y = [&](double y) { return top + (hi.y() - y) * px_per_m; };  // y up on the page
  double range = 0.0;
  for (const PositionScore& p : positions) {
    if (!p.valid) continue;
    const Eigen::Vector3d& e = m.orientation ? p.orientation_error_rad : p.position_error_m;
    range = std::max(range, std::abs(m.scale * e[m.axis]));
  }
  if (range <= 0.0) range = 1.0;
  std::ofstream out(path);
  const double total_w = left + width + 140.0, total_h = top + height + 60.0;
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << total_w << "\" height=\""
      << total_h << "\" font-family=\"sans-serif\" font-size=\"11\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<text x=\"" << left << "\" y=\"20\" font-size=\"14\">" << m.title << " (" << m.unit
      << "), " << facts.lab << ", " << facts.frames_per_position << " frames per position</text>\n"
      << "<text x=\"" << left
      << "\" y=\"36\" fill=\"#555\">live tracker vs the virtual lab's truth; "
      << "calibration " << facts.calibration << "</text>\n"
      << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << width << "\" height=\""
      << height << "\" fill=\"none\" stroke=\"#999\"/>\n";
  for (double x = std::ceil(lo.x()); x <= hi.x(); x += 1.0)
    out << "<text x=\"" << X(x) << "\" y=\"" << top + height + 14 << "\" text-anchor=\"middle\">"
        << Fixed(x, 0) << "</text>\n";
  for (double y = std::ceil(lo.y()); y <= hi.y(); y += 1.0)
    out << "<text x=\"" << left - 6 << "\" y=\"" << Y(y) + 4 << "\" text-anchor=\"end\">"
        << Fixed(y, 0) << "</text>\n";
  out << "<text x=\"" << left + width / 2 << "\" y=\"" << top + height + 30
      << "\" text-anchor=\"middle\">global x (m)</text>\n"
      << "<text x=\"16\" y=\"" << top + height / 2 << "\" transform=\"rotate(-90 16 "
      << top + height / 2 << ")\" text-anchor=\"middle\">global y (m)</text>\n";
  for (std::size_t i = 0; i < facts.units_m.size(); ++i) {
    const double ux = X(facts.units_m[i].x()), uy = Y(facts.units_m[i].y());
    out << "<polygon points=\"" << ux << "," << uy - 8 << " " << ux - 7 << "," << uy + 6 << " "
        << ux + 7 << "," << uy + 6 << "\" fill=\"black\"/>\n"
        << "<text x=\"" << ux + 10 << "\" y=\"" << uy + 4 << "\">unit " << i + 1 << "</text>\n";
  }
  for (const PositionScore& p : positions) {
    const double cx = X(p.floor_m.x()), cy = Y(p.floor_m.y());
    if (!p.valid) {
      out << "<path d=\"M" << cx - 6 << "," << cy - 6 << " L" << cx + 6 << "," << cy + 6 << " M"
          << cx - 6 << "," << cy + 6 << " L" << cx + 6 << "," << cy - 6
          << "\" stroke=\"#888\" stroke-width=\"2\"><title>placement " << p.placement
          << ": invalid (" << p.why_invalid << ")</title></path>\n";
      continue;
    }
    const Eigen::Vector3d& e = m.orientation ? p.orientation_error_rad : p.position_error_m;
    const double v = m.scale * e[m.axis];
    out << "<circle cx=\"" << cx << "\" cy=\"" << cy << "\" r=\"13\" fill=\"" << Colour(v / range)
        << "\" stroke=\"#333\"><title>placement " << p.placement << ": " << Fixed(v, 3) << " "
        << m.unit << "</title></circle>\n"
        << "<text x=\"" << cx << "\" y=\"" << cy + 3.5
        << "\" text-anchor=\"middle\" font-size=\"9\" fill=\""
        << (std::abs(v) > 0.6 * range ? "white" : "black") << "\">"
        << Fixed(v, m.orientation ? 2 : 1) << "</text>\n";
  }
  // The colour scale.
  const double bx = left + width + 30, by = top, bh = std::max(120.0, height);
  for (int k = 0; k < 50; ++k) {
    const double v = 1.0 - 2.0 * k / 49.0;
    out << "<rect x=\"" << bx << "\" y=\"" << by + k * bh / 50 << "\" width=\"18\" height=\""
        << bh / 50 + 0.5 << "\" fill=\"" << Colour(v) << "\"/>\n";
  }
  out << "<rect x=\"" << bx << "\" y=\"" << by << "\" width=\"18\" height=\"" << bh
      << "\" fill=\"none\" stroke=\"#333\"/>\n";
  for (const double v : {1.0, 0.5, 0.0, -0.5, -1.0})
    out << "<text x=\"" << bx + 24 << "\" y=\"" << by + (1.0 - v) / 2.0 * bh + 4 << "\">"
        << Fixed(v * range, m.orientation ? 2 : 1) << "</text>\n";
  out << "<text x=\"" << bx << "\" y=\"" << by + bh + 16 << "\">" << m.unit << "</text>\n"
      << "</svg>\n";
}

}  // namespace

json VerifyReport(const VerifyFacts& facts, const std::vector<PositionScore>& positions) {
  json report = {{"lab", facts.lab},
                 {"plan", facts.plan},
                 {"calibration", facts.calibration},
                 {"seed", facts.seed},
                 {"frames_per_position", facts.frames_per_position},
                 {"duration_s", facts.duration_s},
                 {"positions", positions.size()}};
  int invalid = 0;
  json list = json::array();
  for (const PositionScore& p : positions) {
    invalid += p.valid ? 0 : 1;
    json entry = {{"placement", p.placement},
                  {"floor_m", {p.floor_m.x(), p.floor_m.y()}},
                  {"valid", p.valid},
                  {"poses_valid", p.poses_valid},
                  {"poses_invalid", p.poses_invalid}};
    if (!p.valid) entry["why_invalid"] = p.why_invalid;
    if (p.valid) {
      entry["position_error_mm"] = {1000 * p.position_error_m.x(),
                                    1000 * p.position_error_m.y(),
                                    1000 * p.position_error_m.z()};
      entry["orientation_error_deg"] = {kDeg * p.orientation_error_rad.x(),
                                        kDeg * p.orientation_error_rad.y(),
                                        kDeg * p.orientation_error_rad.z()};
    }
    if (p.true_valid) {
      entry["true_calibration_position_error_mm"] = {1000 * p.true_position_error_m.x(),
                                                     1000 * p.true_position_error_m.y(),
                                                     1000 * p.true_position_error_m.z()};
    }
    list.push_back(entry);
  }
  report["invalid_positions"] = invalid;
  const json estimated = Side(positions, false);
  const json truth = Side(positions, true);
  report.update(estimated);
  report["true_calibration"] = truth;
  report["ratio_to_true_calibration"] = {
      {"mean_abs_error_mm", Ratio(estimated, truth, "mean_abs_error_mm")},
      {"orientation_mean_error_angle_deg",
       Ratio(estimated, truth, "orientation_mean_error_angle_deg")}};
  report["thesis"] = {{"mean_abs_error_mm", 10.0},
                      {"orientation_mean_error_deg", 0.6},
                      {"source", "Mansfield 1990, 6.2.2: ~10 mm and ~0.6 deg over 7.3 m x 3 m"}};
  report["by_position"] = list;
  return report;
}

std::vector<std::filesystem::path> WriteVerifyMaps(const VerifyFacts& facts,
                                                   const std::vector<PositionScore>& positions,
                                                   const std::filesystem::path& dir) {
  const std::vector<MapSpec> maps = {
      {"map-x-mm.svg", "Global X error (figure 6.6)", "mm", 1000.0, 0, false},
      {"map-y-mm.svg", "Global Y error (figure 6.7)", "mm", 1000.0, 1, false},
      {"map-z-mm.svg", "Global Z error (figure 6.8)", "mm", 1000.0, 2, false},
      {"map-alpha-deg.svg", "Global alpha error, about X (figure 6.9)", "deg", kDeg, 0, true},
      {"map-beta-deg.svg", "Global beta error, about Y (figure 6.10)", "deg", kDeg, 1, true},
      {"map-gamma-deg.svg", "Global gamma error, about Z (figure 6.11)", "deg", kDeg, 2, true}};
  std::filesystem::create_directories(dir);
  std::vector<std::filesystem::path> written;
  for (const MapSpec& m : maps) {
    WriteMap(m, facts, positions, dir / m.file);
    written.push_back(dir / m.file);
  }
  return written;
}

}  // namespace lvt::cli
