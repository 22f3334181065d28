#include "demo_live.h"

#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>
#include <thread>

#include "calibration/mirror_model.h"
#include "config/lab_config.h"
#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "demo_stats.h"
#include "geometry/rotation.h"
#include "io/calibration_truth.h"
#include "photogrammetry/rigid_body.h"
#include "runtime/service.h"
#include "runtime/subprocess.h"
#include "sim/lab.h"
#include "sim/spec_toml.h"
#include "tracker_core.h"
#include "tracker_service.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A child's stdout and stderr appended to `log` (the demo's per-step log files).
runtime::SubprocessOptions AppendingTo(const fs::path& log) {
  runtime::SubprocessOptions options;
  options.output = runtime::SubprocessOptions::Output::kAppendToFile;
  options.output_file = log;
  return options;
}
using Clock = std::chrono::steady_clock;
constexpr double kPi = std::numbers::pi;
constexpr double kDegPerRad = 180.0 / kPi;

// The services the live system needs, in the order a reader of the report expects them.
const std::vector<std::string> kLiveServices = {
    "labsim", "camera_gateway", "mirror_controller", "tracker"};

std::string SimScenario(const std::string& scenario) {
  if (scenario == "walk") return "walker";
  if (scenario == "run") return "runner";
  if (scenario == "sprint") return "sprinter";
  if (scenario == "blind-walk") return "blind-walk";
  return {};
}

fs::path MakeWorkdir(const std::string& requested) {
  if (!requested.empty()) {
    fs::create_directories(requested);
    return fs::absolute(requested);
  }
  const char* tmp = std::getenv("TMPDIR");
  const fs::path base = tmp != nullptr && *tmp != '\0' ? fs::path(tmp) : fs::path("/tmp");
  const auto stamp = std::chrono::duration_cast<std::chrono::seconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  const fs::path dir =
      base / ("lvt-demo-" + std::to_string(stamp) + "-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::string UnitFile(const fs::path& dir, int unit_id, const char* kind) {
  return (dir / ("unit" + std::to_string(unit_id) + "-" + kind + ".json")).string();
}

// The run's lab config: the given lab with every unit pointed at this run's calibration,
// the live services enabled, the scenario chosen, and (for parallel runs) its own domain and
// metrics ports. Everything else, [sim] included, is the lab as given.
bool WriteRunConfig(const config::LabConfig& lab,
                    toml::table root,
                    const LiveDemoOptions& options,
                    const fs::path& calib_dir,
                    const fs::path& out,
                    std::vector<std::string>& not_built,
                    std::string& error) {
  toml::table* lab_table = root["lab"].as_table();
  if (lab_table == nullptr) {
    error = "no [lab] table";
    return false;
  }
  if (!lab.cyclonedds_profile.empty()) {
    lab_table->insert_or_assign("cyclonedds_profile",
                                fs::absolute(lab.cyclonedds_profile).string());
  }
  if (options.domain >= 0) lab_table->insert_or_assign("dds_domain", options.domain);
  if (toml::array* units = root["unit"].as_array()) {
    for (toml::node& node : *units) {
      toml::table* unit = node.as_table();
      if (unit == nullptr) continue;
      const int id = static_cast<int>((*unit)["id"].value_or<std::int64_t>(0));
      unit->insert_or_assign("internal_calibration", UnitFile(calib_dir, id, "internal"));
      unit->insert_or_assign("lvt_calibration", UnitFile(calib_dir, id, "lvt"));
    }
  }
  toml::table* services = root["services"].as_table();
  if (services == nullptr) {
    root.insert_or_assign("services", toml::table{});
    services = root["services"].as_table();
  }
  const fs::path bin_dir = runtime::SelfExecutable().parent_path();
  int offset = 0;
  for (auto& [name, node] : *services) {
    toml::table* section = node.as_table();
    if (section == nullptr) continue;
    const std::string service(name.str());
    const bool live =
        std::find(kLiveServices.begin(), kLiveServices.end(), service) != kLiveServices.end();
    std::string executable = "lvt-" + service;
    std::replace(executable.begin(), executable.end(), '_', '-');
    const bool built = fs::exists(bin_dir / executable);
    section->insert_or_assign("enabled", live && built);
    if (!built) not_built.push_back(service);
    if (options.metrics_base_port > 0) {
      section->insert_or_assign("metrics_port", options.metrics_base_port + offset);
      offset += 10;
    }
  }
  if (toml::table* labsim = (*services)["labsim"].as_table()) {
    labsim->insert_or_assign("scenario", SimScenario(options.scenario));
    labsim->insert_or_assign("realtime", true);
    if (options.seed) labsim->insert_or_assign("seed", static_cast<std::int64_t>(*options.seed));
  }
  if (toml::table* subject = root["sim"]["subject"].as_table()) {
    subject->insert_or_assign("scenario", SimScenario(options.scenario));
    // Issue 6's sprint case: the path passes 3 m from the units' row (they stand at the
    // lab's smallest y), with 8 m of run-up and run-out beyond the area so that the subject's
    // turn at each end of its back-and-forth path (instant, in the virtual lab) happens where
    // no mirror is asked to follow it.
    if (options.scenario == "sprint") {
      double units_y = 1e9;
      if (const toml::array* sim_units = root["sim"]["unit"].as_array()) {
        for (const toml::node& u : *sim_units) {
          const toml::table* t = u.as_table();
          const toml::array* c = t ? (*t)["camera_centre_m"].as_array() : nullptr;
          if (c && c->size() == 3) units_y = std::min(units_y, c->get(1)->value_or(1e9));
        }
      }
      if (units_y < 1e8) {
        subject->insert_or_assign("start_m", toml::array{-8.0, units_y + 3.0});
        subject->insert_or_assign("path_length_m", 7.3 + 16.0);
      }
    }
  }
  if (options.seed) {
    if (toml::table* sim = root["sim"].as_table())
      sim->insert_or_assign("seed", static_cast<std::int64_t>(*options.seed));
  }
  std::ofstream file(out);
  file << "# Written by `lvt demo` for one run; the lab it came from is " << lab.path.string()
       << "\n"
       << root << "\n";
  if (!file) {
    error = out.string() + ": cannot write";
    return false;
  }
  return true;
}

// The virtual lab's unit in the thesis' parameters, with its encoder's periodic error.
calibration::UnitModel TrueUnitModel(const io::UnitTruth& t) {
  calibration::UnitModel m;
  m.M_cm = t.M_cm;
  m.x_cm = t.x_cm;
  m.M_om = t.M_om;
  m.x_om = t.x_om;
  m.gamma_rad = t.gamma_rad;
  m.encoder_zero_rad = 0.0;
  calibration::SetEncoderReadingError(m,
                                      t.encoder_periodic_amplitude_rad,
                                      t.encoder_periodic_cycles_per_rev,
                                      t.encoder_periodic_phase_rad);
  return m;
}

double RotationAngleRad(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return geometry::VectorFromRotation(a * b.transpose()).norm();
}

geometry::RigidTransform FromRowMajor(const double (&r)[9], const double (&t)[3]) {
  geometry::RigidTransform x;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) x.rotation(i, j) = r[3 * i + j];
    x.translation[i] = t[i];
  }
  return x;
}

// Key of one LED pulse: the marker and its pulse time (all cameras see the same pulse).
using PulseKey = std::pair<int, std::int64_t>;

struct TruthInstant {
  std::int64_t t_ns = 0;                      // frame start
  std::map<int, Eigen::Vector3d> markers;     // id -> position at its pulse (sim frame)
  std::map<int, std::int64_t> pulse_ns;       // id -> pulse time
  std::map<int, std::set<int>> direct;        // unit -> markers seen by the direct path
  std::map<int, std::set<int>> out_of_field;  // unit -> in reach but off the detector
  std::set<int> reflected;                    // markers some unit saw a reflection of
  std::map<int, double> mirror_angle_rad;     // unit -> true physical angle
  bool subject_in_area = false;               // the markers' centroid over the measurement area
};

// One solution of an instant, from the services (estimated calibration, estimated global
// frame) or from the in-process true-calibration tracker (sim frame).
struct SolvedInstant {
  std::map<int, Eigen::Vector3d> markers;  // id -> position, OK quality only
  std::map<int, int> not_ok;               // id -> lvt_Marker3DQuality of the others
  std::map<int, std::int64_t> pulse_ns;
  std::map<std::string, geometry::RigidTransform> bodies;  // valid poses
  std::map<std::string, std::vector<int>> body_markers;
};

class LiveScore {
 public:
  LiveScore(const geometry::RigidTransform& sim_from_estimated,
            std::set<int> tracked,
            std::map<std::string, std::pair<std::vector<int>, std::vector<Eigen::Vector3d>>> bodies)
      : sim_from_estimated_(sim_from_estimated),
        tracked_(std::move(tracked)),
        bodies_(std::move(bodies)) {}

  void AddTruth(TruthInstant truth) {
    for (const auto& [id, t] : truth.pulse_ns) pulse_to_instant_[{id, t}] = truth.t_ns;
    truths_[truth.t_ns] = std::move(truth);
  }
  // Estimated solutions are keyed by the instant they solve (Markers3D.t_ns, which the
  // instant's RigidBodyPose samples carry too), not by the tracker's seq: a restarted
  // tracker counts from 1 again, and keying by seq let its solutions overwrite the earlier
  // ones. An instant solved twice keeps the later solution.
  void AddEstimated(std::int64_t instant_ns, SolvedInstant s) {
    // Running 3D error for the live status line (the report recomputes it over the same
    // frames as the true calibration's solution).
    for (const auto& [id, position] : s.markers) {
      const auto instant = pulse_to_instant_.find({id, s.pulse_ns.at(id)});
      if (instant == pulse_to_instant_.end()) continue;
      const TruthInstant& truth = truths_.at(instant->second);
      if (auto t = truth.markers.find(id); t != truth.markers.end()) {
        running_error_sum_mm_ += (sim_from_estimated_.Apply(position) - t->second).norm() * 1e3;
        ++running_error_n_;
      }
    }
    estimated_[instant_ns] = std::move(s);
  }
  double running_error_mean_mm() const {
    return running_error_n_ > 0 ? running_error_sum_mm_ / running_error_n_ : std::nan("");
  }
  void AddEstimatedBody(std::int64_t instant_ns,
                        const std::string& name,
                        geometry::RigidTransform pose,
                        std::vector<int> markers) {
    pending_bodies_[instant_ns][name] = {pose, std::move(markers)};
  }
  void AddTrue(SolvedInstant s) { true_.push_back(std::move(s)); }

  json Report(const std::vector<int>& units) {
    // Instant of each solution: from its markers' pulse times.
    std::map<std::int64_t, const SolvedInstant*> est_at, true_at;
    for (auto& [instant_ns, s] : estimated_) {
      if (auto b = pending_bodies_.find(instant_ns); b != pending_bodies_.end()) {
        for (auto& [name, pose] : b->second) {
          s.bodies[name] = pose.first;
          s.body_markers[name] = pose.second;
        }
      }
      if (const auto t = InstantOf(s)) est_at[*t] = &s;
    }
    for (const SolvedInstant& s : true_) {
      if (const auto t = InstantOf(s)) true_at[*t] = &s;
    }
    std::vector<double> err, err_true, err_clean, err_true_clean, err_all;
    std::vector<double> body_pos, body_rot, body_pos_true, body_rot_true;
    int visible_two = 0, tracked_two = 0, missed_no_solution = 0, missed_reflected = 0;
    int visible_two_clean = 0, tracked_two_clean = 0, tracked_two_clean_true = 0;
    std::map<std::string, int> missed_by_quality;
    for (const auto& [t, truth] : truths_) {
      const auto e = est_at.find(t);
      const auto tr = true_at.find(t);
      for (const auto& [id, position] : truth.markers) {
        int units_seeing = 0;
        for (const auto& [unit, seen] : truth.direct) units_seeing += seen.count(id) ? 1 : 0;
        const bool two = units_seeing >= 2;
        const Eigen::Vector3d* est = nullptr;
        if (e != est_at.end()) {
          if (auto it = e->second->markers.find(id); it != e->second->markers.end())
            est = &it->second;
        }
        if (two && !truth.reflected.count(id)) {
          ++visible_two_clean;
          if (est != nullptr) ++tracked_two_clean;
        }
        if (two) {
          ++visible_two;
          if (est != nullptr) {
            ++tracked_two;
          } else if (e == est_at.end()) {
            ++missed_no_solution;
          } else if (auto q = e->second->not_ok.find(id); q != e->second->not_ok.end()) {
            ++missed_by_quality[q->second == lvt_POINT_HIGH_SKEW ? "high_skew" : "extrapolated"];
            if (truth.reflected.count(id)) ++missed_reflected;
          } else {
            ++missed_by_quality["not_reconstructed"];
            if (truth.reflected.count(id)) ++missed_reflected;
          }
        }
        if (est != nullptr)
          err_all.push_back((sim_from_estimated_.Apply(*est) - position).norm() * 1e3);
        const Eigen::Vector3d* tru = nullptr;
        if (tr != true_at.end()) {
          if (auto it = tr->second->markers.find(id); it != tr->second->markers.end())
            tru = &it->second;
        }
        if (two && !truth.reflected.count(id) && tru != nullptr) ++tracked_two_clean_true;
        if (est == nullptr || tru == nullptr) continue;  // the same frames only
        err.push_back((sim_from_estimated_.Apply(*est) - position).norm() * 1e3);
        err_true.push_back((*tru - position).norm() * 1e3);
        if (!truth.reflected.count(id)) {
          err_clean.push_back(err.back());
          err_true_clean.push_back(err_true.back());
        }
      }
      if (e == est_at.end() || tr == true_at.end()) continue;
      for (const auto& [name, pose] : e->second->bodies) {
        const auto tp = tr->second->bodies.find(name);
        if (tp == tr->second->bodies.end()) continue;
        const auto truth_pose = TruthPose(name, truth);
        if (!truth_pose) continue;
        const geometry::RigidTransform est_sim = sim_from_estimated_ * pose;
        body_pos.push_back((est_sim.translation - truth_pose->translation).norm() * 1e3);
        body_rot.push_back(RotationAngleRad(est_sim.rotation, truth_pose->rotation) * kDegPerRad);
        body_pos_true.push_back((tp->second.translation - truth_pose->translation).norm() * 1e3);
        body_rot_true.push_back(RotationAngleRad(tp->second.rotation, truth_pose->rotation) *
                                kDegPerRad);
      }
    }
    json r;
    r["truth_frames"] = truths_.size();
    r["solutions"] = estimated_.size();
    r["solutions_true_calibration"] = true_.size();
    r["markers_visible_to_two_units"] = visible_two;
    r["markers_tracked_of_those"] = tracked_two;
    r["markers_tracked_fraction"] =
        visible_two > 0 ? static_cast<double>(tracked_two) / visible_two : 0.0;
    // Markers two units saw directly with no reflection merged into either image: a SELSPOT
    // centroid cannot be told apart from a reflection of the same pulse (3.2), so these are
    // the ones the cameras can really measure.
    r["markers_visible_to_two_units_no_reflection"] = visible_two_clean;
    r["markers_tracked_fraction_no_reflection"] =
        visible_two_clean > 0 ? static_cast<double>(tracked_two_clean) / visible_two_clean : 0.0;
    r["markers_tracked_fraction_no_reflection_true_calibration"] =
        visible_two_clean > 0 ? static_cast<double>(tracked_two_clean_true) / visible_two_clean
                              : 0.0;
    // Why the others were not: no solution for the instant, or the tracker's verdict on the
    // marker (a reflection merged into a centroid gives a high skew, 2.2.2).
    r["markers_not_tracked"] = {{"no_solution_for_instant", missed_no_solution},
                                {"reflection_reached_them", missed_reflected}};
    for (const auto& [why, n] : missed_by_quality) r["markers_not_tracked"][why] = n;
    const Stats e = Summarise(err), et = Summarise(err_true);
    const Stats bp = Summarise(body_pos), bpt = Summarise(body_pos_true);
    const Stats br = Summarise(body_rot), brt = Summarise(body_rot_true);
    r["error_mm"] = StatsJson(e);
    r["error_mm_true_calibration"] = StatsJson(et);
    r["error_mm_no_reflection"] = StatsJson(Summarise(err_clean));
    r["error_mm_no_reflection_true_calibration"] = StatsJson(Summarise(err_true_clean));
    r["error_mm_every_tracked_marker"] = StatsJson(Summarise(err_all));
    r["body_position_error_mm"] = StatsJson(bp);
    r["body_position_error_mm_true_calibration"] = StatsJson(bpt);
    r["body_orientation_error_deg"] = StatsJson(br);
    r["body_orientation_error_deg_true_calibration"] = StatsJson(brt);
    const auto ratio = [](const Stats& a, const Stats& b) {
      return a.n > 0 && b.n > 0 && b.mean > 0 ? json(a.mean / b.mean) : json(nullptr);
    };
    r["ratio_to_true_calibration"] = {{"error_mean", ratio(e, et)},
                                      {"body_position_mean", ratio(bp, bpt)},
                                      {"body_orientation_mean", ratio(br, brt)}};
    r["mirrors"] = MirrorReport(units);
    return r;
  }

  // Counts for the live status line.
  std::size_t truths() const { return truths_.size(); }

 private:
  std::optional<std::int64_t> InstantOf(const SolvedInstant& s) const {
    for (const auto& [id, t] : s.pulse_ns) {
      if (auto it = pulse_to_instant_.find({id, t}); it != pulse_to_instant_.end())
        return it->second;
    }
    return std::nullopt;
  }

  // The body's true pose as its marker model defines it: the model fitted to the true marker
  // centres of this instant (truth side only), so that the LED standoff and the markers' own
  // placement are not counted as tracking error.
  std::optional<geometry::RigidTransform> TruthPose(const std::string& name,
                                                    const TruthInstant& truth) const {
    const auto b = bodies_.find(name);
    if (b == bodies_.end()) return std::nullopt;
    std::vector<Eigen::Vector3d> model, measured;
    for (std::size_t i = 0; i < b->second.first.size(); ++i) {
      const auto it = truth.markers.find(b->second.first[i]);
      if (it == truth.markers.end()) continue;
      model.push_back(b->second.second[i]);
      measured.push_back(it->second);
    }
    if (model.size() < 3) return std::nullopt;
    const photogrammetry::RigidBodyResult fit = photogrammetry::SolveKabsch(model, measured);
    if (!fit.usable()) return std::nullopt;
    return fit.global_from_body;
  }

  // Per unit: how well its mirror kept the tracked markers in its camera's view while the
  // subject crossed the measurement area (a frame counts as in view when no tracked marker the
  // unit could see, unobstructed, fell off its detector), and the true mirror motion (second
  // differences of the true angle at the frame rate).
  json MirrorReport(const std::vector<int>& units) const {
    json out = json::array();
    for (int unit : units) {
      int frames = 0, frames_in_view = 0, frames_tracked_seen = 0;
      double peak_speed = 0.0, peak_accel = 0.0;
      std::vector<std::pair<std::int64_t, double>> angles;
      for (const auto& [t, truth] : truths_) {
        if (auto a = truth.mirror_angle_rad.find(unit); a != truth.mirror_angle_rad.end())
          angles.emplace_back(t, a->second);
        if (!truth.subject_in_area) continue;
        const auto tracked = [&](int id) { return tracked_.empty() || tracked_.count(id) > 0; };
        const auto off = truth.out_of_field.find(unit);
        const auto seen = truth.direct.find(unit);
        const bool any_off = off != truth.out_of_field.end() &&
                             std::any_of(off->second.begin(), off->second.end(), tracked);
        const bool any_seen = seen != truth.direct.end() &&
                              std::any_of(seen->second.begin(), seen->second.end(), tracked);
        if (!any_off && !any_seen) continue;  // every tracked marker hidden from this unit
        ++frames;
        if (!any_off) ++frames_in_view;
        if (any_seen) ++frames_tracked_seen;
      }
      for (std::size_t i = 2; i < angles.size(); ++i) {
        const double dt1 = (angles[i].first - angles[i - 1].first) * 1e-9;
        const double dt0 = (angles[i - 1].first - angles[i - 2].first) * 1e-9;
        if (dt1 <= 0 || dt0 <= 0) continue;
        const double v1 = (angles[i].second - angles[i - 1].second) / dt1;
        const double v0 = (angles[i - 1].second - angles[i - 2].second) / dt0;
        peak_speed = std::max(peak_speed, std::abs(v1));
        peak_accel = std::max(peak_accel, std::abs(v1 - v0) / (0.5 * (dt0 + dt1)));
      }
      out.push_back({{"unit_id", unit},
                     {"frames", frames},
                     {"frames_all_tracked_markers_in_view", frames_in_view},
                     {"frames_some_tracked_marker_seen", frames_tracked_seen},
                     {"in_view_fraction", frames > 0 ? double(frames_in_view) / frames : 0.0},
                     {"peak_speed_rad_s", peak_speed},
                     {"peak_accel_rad_s2", peak_accel}});
    }
    return out;
  }

  geometry::RigidTransform sim_from_estimated_;
  std::set<int> tracked_;  // markers the mirrors were told to track (empty: all)
  std::map<std::string, std::pair<std::vector<int>, std::vector<Eigen::Vector3d>>> bodies_;
  std::map<std::int64_t, TruthInstant> truths_;
  std::map<PulseKey, std::int64_t> pulse_to_instant_;
  std::map<std::int64_t, SolvedInstant> estimated_;  // by Markers3D.t_ns
  std::map<std::int64_t,
           std::map<std::string, std::pair<geometry::RigidTransform, std::vector<int>>>>
      pending_bodies_;
  std::vector<SolvedInstant> true_;
  double running_error_sum_mm_ = 0.0;
  long long running_error_n_ = 0;
};

SolvedInstant FromSolution(const tracker::Solution& s) {
  SolvedInstant out;
  for (const tracker::MarkerSolution& m : s.markers) {
    if (m.quality != tracker::kPointOk) continue;
    out.markers[m.marker_id] = m.position_m;
    out.pulse_ns[m.marker_id] = m.t_sample_ns;
  }
  for (const tracker::BodySolution& b : s.bodies) {
    if (!b.valid) continue;
    out.bodies[b.name] = b.global_from_body;
    out.body_markers[b.name] = b.marker_ids;
  }
  return out;
}

std::string Fixed(double x, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << x;
  return out.str();
}

int Fail(const std::string& message) {
  std::cerr << "lvt demo: " << message << "\n";
  return 1;
}

}  // namespace

int RunLiveDemo(const LiveDemoOptions& options) {
  const std::string sim_scenario = SimScenario(options.scenario);
  if (sim_scenario.empty()) {
    std::cerr << "lvt demo: --scenario " << options.scenario
              << ": expected static, walk, run, sprint or blind-walk\n";
    return 2;
  }
  const auto t_start = Clock::now();
  const auto elapsed = [&] {
    return Fixed(std::chrono::duration<double>(Clock::now() - t_start).count(), 1) + " s";
  };
  const config::ConfigResult config = config::LoadLabConfig(options.lab);
  if (!config.usable()) {
    std::cerr << "lvt demo: " << config.ErrorText() << "\n";
    return 2;
  }
  const config::LabConfig& lab = *config.config;
  toml::table root;
  try {
    root = toml::parse_file(options.lab);
  } catch (const toml::parse_error& e) {
    std::cerr << "lvt demo: " << options.lab << ":" << e.source().begin.line << ": "
              << e.description() << "\n";
    return 2;
  }
  const fs::path work = MakeWorkdir(options.workdir);
  const fs::path calib_dir = work / "calib";
  const fs::path logs = work / "logs";
  fs::create_directories(calib_dir);
  fs::create_directories(logs);
  const std::string self = runtime::SelfExecutable().string();
  std::cout << "lvt demo --scenario " << options.scenario << ": run folder " << work.string()
            << std::endl;

  // 1. Calibration with the tool's own commands, as a researcher would run them.
  const std::string data = (work / "calibration-data.csv").string();
  std::vector<std::vector<std::string>> steps;
  std::vector<std::string> collect = {
      "sim", "calibration-data", "--lab", options.lab, "--out", data};
  if (options.seed) collect.insert(collect.end(), {"--seed", std::to_string(*options.seed)});
  if (options.calibration_frames)
    collect.insert(collect.end(), {"--frames", std::to_string(*options.calibration_frames)});
  steps.push_back(collect);
  steps.push_back({"calib", "internal", "--input", data, "--output-dir", calib_dir.string()});
  std::vector<std::string> lvt_step = {
      "calib", "lvt", "--input", data, "--output-dir", calib_dir.string(), "--internal"};
  for (const config::UnitConfig& u : lab.units)
    lvt_step.push_back(UnitFile(calib_dir, u.id, "internal"));
  steps.push_back(lvt_step);
  for (const auto& step : steps) {
    std::string command = "lvt";
    for (const std::string& a : step) command += " " + a;
    std::cout << "[calibrate] " << command << std::endl;
    std::vector<std::string> argv = {self};
    argv.insert(argv.end(), step.begin(), step.end());
    runtime::Subprocess child(argv, AppendingTo(logs / "calibration.log"));
    const int code = child.started() ? child.WaitToEnd() : -1;
    if (code != 0) {
      return Fail("`" + command + "` failed (exit " + std::to_string(code) + ")" +
                  (child.error().empty() ? "" : ": " + child.error()) + "; see " +
                  (logs / "calibration.log").string());
    }
  }
  std::cout << "[calibrate] unit calibration files in " << calib_dir.string() << " (" << elapsed()
            << ")" << std::endl;

  // 2. The run's lab config.
  const fs::path run_config = work / "lab.toml";
  std::vector<std::string> not_built;
  std::string error;
  if (!WriteRunConfig(lab, root, options, calib_dir, run_config, not_built, error))
    return Fail(error);
  const config::ConfigResult run_lab = config::LoadLabConfig(run_config);
  if (!run_lab.usable()) return Fail(run_lab.ErrorText());
  const int domain = run_lab.config->dds_domain;

  // 3. Truth side: the sensors (for the true normalisation), the true units, and the datum
  // between the estimated global frame (placement 0's structure as its nominal geometry
  // defines it) and the sim frame, fitted on the true marker centres of placement 0.
  sim::LabSpecResult spec = sim::LabSpecFromConfig(*run_lab.config);
  if (!spec.usable()) return Fail(spec.ErrorText());
  const sim::Lab truth_lab(spec.spec);
  const io::CalibrationTruthResult truth_file = io::ReadCalibrationTruth(data + ".truth.json");
  if (!truth_file.status.ok) return Fail(truth_file.status.ToString());
  const io::CalibrationTruth& truth = truth_file.truth;
  const config::BodyConfig* structure = nullptr;
  std::map<std::string, std::pair<std::vector<int>, std::vector<Eigen::Vector3d>>> body_models;
  std::vector<tracker::BodyDefinition> bodies;
  for (const config::BodyConfig& b : lab.bodies) {
    if (b.name == "structure") structure = &b;
    body_models[b.name] = {b.marker_ids, b.markers_m};
    bodies.push_back({b.name, b.marker_ids, b.markers_m});
  }
  if (structure == nullptr || truth.placements.empty())
    return Fail("the lab needs a [[body]] \"structure\" and the truth a placement 0 for the datum");
  std::vector<Eigen::Vector3d> datum_nominal, datum_true;
  for (const io::StructureMarker& m : truth.structure_true) {
    const int id = sim::Lab::kStructureFirstId + m.marker_id - 1;
    for (std::size_t i = 0; i < structure->marker_ids.size(); ++i) {
      if (structure->marker_ids[i] != id) continue;
      datum_nominal.push_back(structure->markers_m[i]);
      datum_true.push_back(truth.placements[0].global_from_structure_rotation * m.position_m +
                           truth.placements[0].global_from_structure_translation_m);
    }
  }
  const photogrammetry::RigidBodyResult datum =
      photogrammetry::SolveKabsch(datum_nominal, datum_true);
  if (!datum.usable()) return Fail("scoring datum: structure markers do not match");
  std::set<int> tracked_markers;
  for (const std::string& name : options.track_bodies) {
    const auto b = body_models.find(name);
    if (b == body_models.end()) return Fail("--track-bodies: no [[body]] named \"" + name + "\"");
    tracked_markers.insert(b->second.first.begin(), b->second.first.end());
  }
  LiveScore score(datum.global_from_body, tracked_markers, body_models);

  // The same solver settings as the tracker service ([services.tracker]); only the
  // calibration differs.
  std::vector<config::ConfigError> tracker_errors;
  const tracker::TrackerServiceOptions tracker_options =
      tracker::LoadTrackerServiceOptions(*run_lab.config, tracker_errors);
  if (!tracker_errors.empty()) return Fail(tracker_errors.front().ToString());
  tracker::TrackerCore true_tracker(tracker_options.core, bodies);
  std::vector<int> unit_ids;
  for (const io::UnitTruth& u : truth.units) {
    true_tracker.SetCalibration(u.unit_id, TrueUnitModel(u), 1);
    unit_ids.push_back(u.unit_id);
  }

  // 4. The monitor, then the live system.
  dds::Participant participant(
      domain,
      dds::ChooseProfile(run_lab.config->cyclonedds_profile.empty()
                             ? std::string()
                             : "file://" + run_lab.config->cyclonedds_profile.string()));
  dds::Topic<lvt_GroundTruth> truth_topic(participant);
  dds::Topic<lvt_Markers3D> markers_topic(participant);
  dds::Topic<lvt_RigidBodyPose> pose_topic(participant);
  dds::Topic<lvt_CameraFrame> frame_topic(participant);
  dds::Topic<lvt_MirrorState> mirror_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 2000;
  dds::QosOptions frames_qos = deep;
  frames_qos.rate_hz = lab.units.empty() ? 0.0 : lab.units.front().frame_rate_hz;
  dds::Reader<lvt_GroundTruth> truth_reader(participant, truth_topic, deep);
  dds::Reader<lvt_Markers3D> markers_reader(participant, markers_topic, deep);
  dds::Reader<lvt_RigidBodyPose> pose_reader(participant, pose_topic, deep);
  dds::Reader<lvt_CameraFrame> frame_reader(participant, frame_topic, frames_qos);
  dds::Reader<lvt_MirrorState> mirror_reader(participant, mirror_topic, deep);
  dds::Topic<lvt_MirrorCommand> command_topic(participant);
  dds::Writer<lvt_MirrorCommand> command_writer(participant, command_topic);
  // The tracked set as an operator gives it: TRACK with those markers, to every controller.
  // Sent again every half second while the services start (a controller acts once per seq).
  std::vector<std::uint16_t> track_ids(tracked_markers.begin(), tracked_markers.end());
  auto last_command = Clock::now() - std::chrono::seconds(1);
  const auto send_track_commands = [&] {
    if (track_ids.empty() || Clock::now() - last_command < std::chrono::milliseconds(500)) return;
    last_command = Clock::now();
    for (int unit : unit_ids) {
      lvt_MirrorCommand c{};
      c.unit_id = unit;
      c.seq = 1;
      c.t_ns = runtime::LabClockNs();
      c.mode = lvt_MIRROR_TRACK;
      (void)dds::SetString(c.issuer, "lvt demo");
      dds::BorrowSequence(c.track_marker_ids, std::span<std::uint16_t>(track_ids));
      (void)command_writer.Write(c);
    }
  };

  std::cout << "[live] lvt up " << run_config.string() << " (services: ";
  for (const std::string& s : kLiveServices) {
    if (std::find(not_built.begin(), not_built.end(), s) == not_built.end()) std::cout << s << " ";
  }
  std::cout << "), logs in " << logs.string() << std::endl;
  runtime::Subprocess up({self, "up", run_config.string()}, AppendingTo(logs / "lvt-up.log"));
  if (!up.started()) return Fail("lvt up: " + up.error());

  // Scored: `duration_s` of lab time from one second after every unit's rays are first in
  // triangulated points (the services start in any order, and the mirrors need a moment to
  // find the subject); by default one whole back-and-forth of the subject's path.
  double duration_s = options.duration_s;
  if (duration_s <= 0.0) {
    const double speed = spec.spec.subject.speed_m_s > 0.0 ? spec.spec.subject.speed_m_s
                         : sim_scenario == "walker"        ? 1.4
                         : sim_scenario == "runner"        ? 4.0
                         : sim_scenario == "sprinter"      ? 10.0
                                                           : 0.8;
    duration_s = std::clamp(2.0 * spec.spec.subject.path_length_m / speed, 4.0, 60.0);
  }
  std::int64_t scoring_from_ns = 0;  // 0: not started
  // Latency of an instant, in three legs (lab clock): the end of its exposure -> the last of
  // its CameraFrames written (labsim hands it over, the gateway corrects it) -> its
  // Markers3D written (delivery to the tracker, grouping, solving) -> received here (delivery,
  // plus up to one 5 ms pass of this loop). `latency_us` is the first two together: from the
  // end of the exposure, where the tracker's own metric starts at mid-exposure (t_ns).
  std::vector<double> latency_us, to_frame_us, to_markers_us, to_monitor_us;
  std::uint64_t frames = 0;
  struct FrameTimes {
    std::int64_t exposure_end_ns = 0;
    std::int64_t last_published_ns = 0;  // the latest of the units' CameraFrames
    std::size_t frames = 0;              // units whose frame the demo has received
  };
  // All units expose together (one LED pulse is sampled by every camera), so the frame start
  // names the instant.
  std::map<std::int64_t, FrameTimes> exposure;  // frame start -> its times
  auto last_status = Clock::now();
  const auto hard_stop = Clock::now() + std::chrono::duration<double>(duration_s + 60.0);
  bool running = true;
  std::uint64_t markers_total = 0;
  while (running && Clock::now() < hard_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (score.truths() < 2000) send_track_commands();
    for (const auto& s : truth_reader.Take(512)) {
      if (!s.valid()) continue;
      TruthInstant t;
      t.t_ns = s.data.t_ns;
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        t.markers[m.marker_id] = {m.position_m[0], m.position_m[1], m.position_m[2]};
        t.pulse_ns[m.marker_id] = m.t_sample_ns;
      }
      for (const auto& v : dds::ViewSequence(s.data.views)) {
        for (auto id : dds::ViewSequence(v.direct_marker_ids)) t.direct[v.unit_id].insert(id);
        for (auto id : dds::ViewSequence(v.reflected_marker_ids)) t.reflected.insert(id);
        for (auto id : dds::ViewSequence(v.out_of_field_marker_ids))
          t.out_of_field[v.unit_id].insert(id);
      }
      for (const auto& m : dds::ViewSequence(s.data.mirrors))
        t.mirror_angle_rad[m.unit_id] = m.angle_rad;
      if (!t.markers.empty()) {
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        for (const auto& [id, p] : t.markers) centroid += p;
        centroid /= static_cast<double>(t.markers.size());
        // Over the area, with a quarter metre of the body's own width across it (the sprint
        // path runs along the area's edge, 3 m from the units).
        const sim::SubjectSpec& area = spec.spec.subject;
        constexpr double kBodyHalfWidthM = 0.25;
        t.subject_in_area = centroid.x() >= area.area_min_m.x() &&
                            centroid.x() <= area.area_max_m.x() &&
                            centroid.y() >= area.area_min_m.y() - kBodyHalfWidthM &&
                            centroid.y() <= area.area_max_m.y() + kBodyHalfWidthM;
      }
      if (scoring_from_ns == 0 || t.t_ns < scoring_from_ns) continue;
      if (t.t_ns - scoring_from_ns > static_cast<std::int64_t>(duration_s * 1e9)) running = false;
      score.AddTruth(std::move(t));
    }
    for (const auto& s : frame_reader.Take(512)) {
      if (!s.valid()) continue;
      ++frames;
      FrameTimes& times = exposure[s.data.t_exposure_start_ns];
      times.exposure_end_ns = s.data.t_exposure_end_ns;
      times.last_published_ns = std::max(times.last_published_ns, s.data.t_published_ns);
      ++times.frames;
      if (!truth_lab.has_unit(s.data.unit_id)) continue;
      const sim::SelspotSensor& sensor = truth_lab.unit(s.data.unit_id).sensor();
      tracker::FrameInput f;
      f.unit_id = s.data.unit_id;
      f.frame_seq = s.data.frame_seq;
      f.t_exposure_start_ns = s.data.t_exposure_start_ns;
      f.t_exposure_end_ns = s.data.t_exposure_end_ns;
      f.principal_distance_su = sensor.spec().principal_distance_su;
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        tracker::MarkerObservation o;
        o.marker_id = m.marker_id;
        // The same detections the services used; only the calibration differs.
        o.usable = m.status == lvt_MARKER_OK;
        o.normalized = sensor.TrueNormalized(Eigen::Vector2d(m.u_raw_su, m.v_raw_su));
        o.intensity = m.intensity;
        o.t_sample_ns = m.t_sample_ns;
        f.markers.push_back(o);
      }
      true_tracker.AddFrame(f);
    }
    for (const auto& s : mirror_reader.Take(512)) {
      if (!s.valid()) continue;
      std::vector<std::pair<std::int64_t, double>> samples;
      for (const auto& m : dds::ViewSequence(s.data.samples))
        samples.emplace_back(m.t_ns, m.encoder_angle_rad);
      true_tracker.AddMirrorSamples(s.data.unit_id, samples);
    }
    const std::int64_t now_ns = runtime::LabClockNs();
    for (const auto& s : markers_reader.Take(512)) {
      if (!s.valid()) continue;
      // The system has found the subject once every unit's rays are in triangulated points
      // (every mirror pointing at it); scoring starts a second later.
      if (scoring_from_ns == 0) {
        std::set<int> contributing;
        for (const auto& m : dds::ViewSequence(s.data.markers)) {
          if (m.quality != lvt_POINT_OK) continue;
          for (auto u : dds::ViewSequence(m.unit_ids)) contributing.insert(u);
        }
        if (contributing.size() == unit_ids.size()) {
          scoring_from_ns = s.data.t_ns + 1'000'000'000;
          std::cout << "[live] every unit's rays in the solution after " << elapsed()
                    << "; scoring " << duration_s << " s from one second later" << std::endl;
        }
      }
      SolvedInstant solved;
      std::int64_t last_pulse = 0;
      for (const auto& m : dds::ViewSequence(s.data.markers)) {
        ++markers_total;
        if (m.quality != lvt_POINT_OK) {
          solved.not_ok[m.marker_id] = m.quality;
          solved.pulse_ns[m.marker_id] = m.t_sample_ns;
          continue;
        }
        solved.markers[m.marker_id] = {m.position_m[0], m.position_m[1], m.position_m[2]};
        solved.pulse_ns[m.marker_id] = m.t_sample_ns;
        last_pulse = std::max(last_pulse, m.t_sample_ns);
      }
      if (last_pulse > 0) {
        auto it = exposure.upper_bound(last_pulse);
        if (it != exposure.begin()) {
          --it;
          const FrameTimes& times = it->second;
          const std::int64_t published_ns = s.data.t_published_ns;
          if (times.exposure_end_ns >= last_pulse && published_ns > 0) {
            latency_us.push_back((published_ns - times.exposure_end_ns) * 1e-3);
            // The split needs the latest unit's frame, which may reach the demo after the
            // solution: only instants whose every frame is here.
            if (times.frames >= unit_ids.size()) {
              to_frame_us.push_back((times.last_published_ns - times.exposure_end_ns) * 1e-3);
              to_markers_us.push_back((published_ns - times.last_published_ns) * 1e-3);
            }
            to_monitor_us.push_back((now_ns - published_ns) * 1e-3);
          }
        }
      }
      score.AddEstimated(s.data.t_ns, std::move(solved));
    }
    for (const auto& s : pose_reader.Take(512)) {
      if (!s.valid() || !s.data.valid) continue;
      std::vector<int> ids;
      for (auto id : dds::ViewSequence(s.data.marker_ids)) ids.push_back(id);
      score.AddEstimatedBody(
          s.data.t_ns,
          std::string(dds::GetString(s.data.body_name)),
          FromRowMajor(s.data.global_from_body_rotation, s.data.global_from_body_translation_m),
          std::move(ids));
    }
    for (const tracker::Solution& solution : true_tracker.Poll(now_ns))
      score.AddTrue(FromSolution(solution));
    if (exposure.size() > 4000) exposure.erase(exposure.begin());
    if (Clock::now() - last_status > std::chrono::seconds(1)) {
      last_status = Clock::now();
      const Stats l = Summarise(latency_us);
      std::cout << "[live] " << elapsed() << ": truth frames " << score.truths()
                << ", camera frames " << frames << ", 3D markers " << markers_total
                << ", mean 3D error "
                << (std::isfinite(score.running_error_mean_mm())
                        ? Fixed(score.running_error_mean_mm(), 1) + " mm"
                        : std::string("-"))
                << ", latency p50 " << (l.n > 0 ? Fixed(l.median, 0) + " us" : std::string("-"))
                << std::endl;
    }
  }
  std::cout << "[live] stopping the services" << std::endl;
  const int up_code = up.Stop(std::chrono::milliseconds(5000));
  for (const tracker::Solution& solution : true_tracker.Flush())
    score.AddTrue(FromSolution(solution));

  // 5. Report.
  json report = score.Report(unit_ids);
  report["lab"] = lab.name;
  report["scenario"] = options.scenario;
  report["run_folder"] = work.string();
  report["frames"] = score.truths();
  report["camera_frames"] = frames;
  report["units"] = unit_ids.size();
  report["latency_us"] = StatsJson(Summarise(latency_us));
  report["latency_breakdown_us"] = {
      {"exposure_end_to_camera_frame", StatsJson(Summarise(to_frame_us))},
      {"camera_frame_to_markers3d", StatsJson(Summarise(to_markers_us))},
      {"markers3d_to_demo", StatsJson(Summarise(to_monitor_us))}};
  report["deadline_missed"] = frame_reader.counters().deadline_missed.load();
  report["recording"] = nullptr;  // no recorder service yet
  report["lvt_up_exit"] = up_code;
  report["not_built"] = not_built;
  std::cout << "\nreport (" << elapsed() << "):\n" << report.dump(2) << std::endl;
  if (!options.report.empty()) {
    std::ofstream out(options.report);
    out << report.dump(2) << "\n";
    if (!out) return Fail(options.report + ": cannot write");
    std::cout << "report -> " << options.report << std::endl;
  }
  return 0;
}

}  // namespace lvt::cli
