#include "calibrator.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "config/lab_config.h"
#include "wire/unit_calibration.h"

namespace lvt::calibrator {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;
// The SELSPOT detector's centre (raw SU, 12 bits): where aiming puts the structure's image.
const Eigen::Vector2d kDetectorCentreSu(2048.0, 2048.0);
// A secant step is never larger than this: the image motion is only locally linear.
constexpr double kMaxCentringStepRad = 0.3;
// A unit that saw nothing at one table angle is looked for again once the table has turned
// more than this away (the LEDs' lobe is about +-60 deg wide).
constexpr double kRescanTableTurnRad = 1.0;
// Rig placement index that takes the structure away (RigCommand, labsim.h).
constexpr unsigned kRemoveStructure = 65535;

const config::BodyConfig* FindBody(const config::LabConfig& lab, const std::string& name) {
  for (const config::BodyConfig& b : lab.bodies)
    if (b.name == name) return &b;
  return nullptr;
}

std::string Seconds(double s) {
  std::ostringstream out;
  out.precision(s < 10 ? 2 : 0);
  out << std::fixed << s << " s";
  return out.str();
}

// Scan angles from `start` outward, alternating sides, `step` apart, within [lo, hi].
std::vector<double> ScanAngles(double start, double step, double lo, double hi) {
  std::vector<double> angles;
  start = std::clamp(start, lo, hi);
  angles.push_back(start);
  for (int k = 1; k < 1000; ++k) {
    const double up = start + k * step, down = start - k * step;
    if (up > hi && down < lo) break;
    if (up <= hi) angles.push_back(up);
    if (down >= lo) angles.push_back(down);
  }
  return angles;
}

}  // namespace

Calibrator::Calibrator(runtime::ServiceContext& ctx, CalibratorOptions options)
    : ctx_(ctx),
      options_(std::move(options)),
      unit_ids_([&] {
        std::vector<int> ids;
        for (const config::UnitConfig& u : ctx.lab().units) ids.push_back(u.id);
        return ids;
      }()),
      structure_ids_([&] {
        std::set<int> ids;
        if (const config::BodyConfig* b = FindBody(ctx.lab(), options_.plan.structure_body))
          ids.insert(b->marker_ids.begin(), b->marker_ids.end());
        return ids;
      }()),
      link_(ctx, unit_ids_, structure_ids_) {}

std::string Calibrator::CheckLab() const {
  const config::LabConfig& lab = ctx_.lab();
  if (unit_ids_.empty()) return "the lab config has no [[unit]] to calibrate";
  if (FindBody(lab, options_.plan.structure_body) == nullptr)
    return "the plan's structure_body \"" + options_.plan.structure_body +
           "\" is no [[body]] of the lab config: add the structure's nominal geometry as a "
           "[[body]] (deploy/labs/virtual-lab-2.toml has the thesis' table 4.2)";
  for (const MeasuredDistance& d : options_.plan.distances) {
    if (!structure_ids_.count(d.marker_a) || !structure_ids_.count(d.marker_b))
      return "plan " + options_.plan.path.string() + ": structure_distance between " +
             std::to_string(d.marker_a) + " and " + std::to_string(d.marker_b) +
             ": not both markers of the [[body]] \"" + options_.plan.structure_body + "\"";
  }
  const AcquirePlan& a = options_.plan.acquire;
  for (const config::UnitConfig& u : lab.units) {
    const double travel = u.mirror_drive.soft_limit_max_rad - u.mirror_drive.soft_limit_min_rad;
    if (travel < 2.0 * a.scan_margin_rad + a.probe_rad)
      return "unit " + std::to_string(u.id) + "'s mirror travels " + std::to_string(travel) +
             " rad between its soft limits, less than the plan's scan margins and probe; make "
             "acquire.scan_margin_deg smaller";
    if (u.internal_calibration.empty() || !fs::exists(u.internal_calibration))
      return "unit " + std::to_string(u.id) +
             " has no internal calibration file (internal_calibration in its [[unit]]): the LVT "
             "plan needs the corrected images; make one with `lvt calib internal`";
  }
  return {};
}

void Calibrator::Progress(const std::string& what) {
  const int total = options_.plan.steps();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  std::string left = "";
  if (steps_done_ > 0)
    left = ", about " + Seconds(elapsed / steps_done_ * (total - steps_done_)) + " left";
  const std::string message =
      "step " + std::to_string(steps_done_) + " of " + std::to_string(total) + left + ": " + what;
  ctx_.SetRunning(std::string(options_.plan.kind == "verify" ? "verifying (" : "calibrating (") +
                  options_.plan.name + "), " + message);
}

std::map<int, Centroid> Calibrator::LookAt(const std::map<int, double>& angles, WaitResult& r) {
  std::map<int, Centroid> out;
  r = link_.MoveMirrors(angles, 0.02, timeout());
  if (!r.ok) return out;
  std::vector<int> units;
  for (const auto& e : angles) units.push_back(e.first);
  std::map<int, UnitWindow> windows;
  r = link_.Observe(units, options_.plan.acquire.frames, windows, timeout());
  if (!r.ok) return out;
  for (const auto& [id, w] : windows) {
    Centroid c;
    int used = 0;
    for (const Centroid& f : w.centroids) {
      if (f.markers == 0) continue;
      c.su += f.su;
      c.markers = std::max(c.markers, f.markers);
      ++used;
    }
    if (used > 0) c.su /= used;
    out[id] = c;
  }
  return out;
}

std::chrono::duration<double> Calibrator::timeout(int frames) const {
  double slowest_hz = 1e9;
  for (const config::UnitConfig& u : ctx_.lab().units)
    slowest_hz = std::min(slowest_hz, u.frame_rate_hz > 0.0 ? u.frame_rate_hz : 200.0);
  return std::chrono::duration<double>(options_.plan.step_timeout_s + 2.0 * frames / slowest_hz);
}

double Calibrator::Travel(int unit_id, double angle_rad) const {
  const config::UnitConfig* u = ctx_.lab().FindUnit(unit_id);
  const double margin = options_.plan.acquire.scan_margin_rad;
  return std::clamp(angle_rad,
                    u->mirror_drive.soft_limit_min_rad + margin,
                    u->mirror_drive.soft_limit_max_rad - margin);
}

WaitResult Calibrator::Acquire(int placement_step, const std::set<int>& units) {
  const AcquirePlan& a = options_.plan.acquire;
  std::map<int, std::vector<double>> scan;
  for (const config::UnitConfig& u : ctx_.lab().units) {
    if (!units.count(u.id)) continue;
    const double start = aims_.count(u.id) ? aims_[u.id].angle_rad : link_.EncoderAngle(u.id);
    scan[u.id] = ScanAngles(start,
                            a.scan_step_rad,
                            u.mirror_drive.soft_limit_min_rad + a.scan_margin_rad,
                            u.mirror_drive.soft_limit_max_rad - a.scan_margin_rad);
  }
  std::map<int, Aim> found;
  for (const auto& [id, aim] : aims_)
    if (!units.count(id)) found[id] = aim;  // not scanned now: kept as it was
  std::map<int, Centroid> seen;
  for (std::size_t k = 0;; ++k) {
    std::map<int, double> angles;
    for (const auto& [id, list] : scan)
      if (!(found.count(id) && found[id].found) && k < list.size()) angles[id] = list[k];
    if (angles.empty()) break;
    Progress("placement " + std::to_string(placement_step + 1) + ": looking for the structure");
    WaitResult r;
    const std::map<int, Centroid> look = LookAt(angles, r);
    if (!r.ok) return r;
    for (const auto& [id, c] : look) {
      ctx_.log().debug("unit {}: {} structure markers at {:.3f} rad", id, c.markers, angles[id]);
      if (c.markers < a.min_markers) continue;
      found[id].angle_rad = angles[id];
      found[id].found = true;
      seen[id] = c;
    }
  }
  for (int id : units) {
    if (!(found.count(id) && found[id].found)) {
      // Not fatal: at some placements and table angles a unit sees the LEDs' backs (6.2.2
      // chose positions "at which both cameras could view all 16 markers"); it gives no rows
      // until the table turns them towards it.
      ctx_.log().info(
          "unit {} did not see {} markers of the structure anywhere in its mirror's travel at "
          "placement {}, table {:.0f} deg",
          id,
          a.min_markers,
          placement_step + 1,
          table_angle_rad_ * 180.0 / kPi);
      scanned_at_table_rad_[id] = table_angle_rad_;
      Aim lost = aims_.count(id) ? aims_[id] : Aim{};
      lost.found = false;
      found[id] = lost;
    }
  }
  // Probe each mirror by a small step to learn how the image moves, then centre.
  std::map<int, double> probe;
  for (auto& [id, aim] : found)
    // Towards the middle of the travel, so the probe never meets a soft limit.
    if (aim.found && units.count(id))
      probe[id] = Travel(id, aim.angle_rad + (aim.angle_rad > 0.0 ? -a.probe_rad : a.probe_rad));
  WaitResult r;
  const std::map<int, Centroid> probed = LookAt(probe, r);
  if (!r.ok) return r;
  for (auto& [id, aim] : found) {
    if (!aim.found || !probed.count(id)) continue;
    const Centroid& c = probed.at(id);
    if (c.markers >= a.min_markers) {
      aim.dc_drad = (c.su - seen[id].su) / (probe[id] - aim.angle_rad);
      aim.angle_rad = probe[id];
      seen[id] = c;
    }
  }
  aims_ = found;
  return Centre(aims_);
}

WaitResult Calibrator::Recentre() { return Centre(aims_); }

WaitResult Calibrator::Centre(std::map<int, Aim>& aims) {
  const AcquirePlan& a = options_.plan.acquire;
  std::set<int> active;
  for (const auto& [id, aim] : aims)
    if (aim.found && aim.dc_drad.squaredNorm() > 0.0) active.insert(id);
  // Where each image is now, at the aim angle.
  std::map<int, double> here;
  for (int id : active) here[id] = aims[id].angle_rad;
  WaitResult r;
  std::map<int, Centroid> now = LookAt(here, r);
  if (!r.ok) return r;
  // A unit that no longer sees the structure (the table turned its LEDs away) keeps its aim.
  for (const auto& [id, c] : now)
    if (c.markers < a.min_markers) active.erase(id);
  for (int step = 0; step < a.max_centring_steps && !active.empty(); ++step) {
    std::map<int, double> next;
    for (int id : active) {
      const Aim& aim = aims[id];
      const double s = CentringStep(now[id].su, aim.dc_drad, kDetectorCentreSu);
      if (std::abs(s) * aim.dc_drad.norm() < a.centred_su) continue;
      next[id] =
          Travel(id, aim.angle_rad + std::clamp(s, -kMaxCentringStepRad, kMaxCentringStepRad));
      if (std::abs(next[id] - aim.angle_rad) < 1e-6) next.erase(id);  // at the end of its travel
    }
    for (auto it = active.begin(); it != active.end();)
      it = next.count(*it) ? std::next(it) : active.erase(it);
    if (next.empty()) break;
    const std::map<int, Centroid> moved = LookAt(next, r);
    if (!r.ok) return r;
    for (const auto& [id, angle] : next) {
      Aim& aim = aims[id];
      const Centroid& c = moved.at(id);
      if (c.markers < a.min_markers) {
        active.erase(id);  // the step lost the structure: keep the last good aim
        continue;
      }
      // Secant update of the image motion, when the step was long enough to measure it.
      const double da = angle - aim.angle_rad;
      if (std::abs(da) > 1e-3) {
        const Eigen::Vector2d dc = (c.su - now[id].su) / da;
        if (dc.norm() > 0.2 * aim.dc_drad.norm()) aim.dc_drad = dc;
      }
      aim.angle_rad = angle;
      now[id] = c;
    }
  }
  return WaitResult::Ok();
}

WaitResult Calibrator::ObserveStep(int placement, std::int64_t table_step, double offset_rad) {
  const CalibrationPlan& plan = options_.plan;
  std::map<int, double> angles;
  std::vector<int> units;
  for (const auto& [id, aim] : aims_) {
    if (!aim.found) continue;
    angles[id] = Travel(id, aim.angle_rad + offset_rad);
    units.push_back(id);
  }
  ++steps_done_;
  if (units.empty()) return WaitResult::Ok();
  WaitResult r = link_.MoveMirrors(angles, plan.settle_s, timeout());
  if (!r.ok) return r;
  std::map<int, UnitWindow> windows;
  r = link_.Observe(units, plan.frames_per_step, windows, timeout(plan.frames_per_step));
  if (!r.ok) return r;
  const int min_samples =
      std::max(1, static_cast<int>(std::ceil(plan.min_detected_fraction * plan.frames_per_step)));
  for (const config::UnitConfig& u : ctx_.lab().units) {
    if (!windows.count(u.id)) continue;
    const ObservationAccumulator& frames = windows.at(u.id).frames;
    const double encoder = frames.MeanEncoderAngle();
    if (!std::isfinite(encoder)) {
      r.ok = false;
      r.error = "unit " + std::to_string(u.id) + ": no encoder samples during the observation";
      return r;
    }
    const double counts_per_rad =
        static_cast<double>(u.mirror_drive.encoder_counts_per_rev) / (2.0 * kPi);
    const std::int64_t count = std::llround(encoder * counts_per_rad);
    for (const auto& [marker, m] : frames.Markers(min_samples)) {
      io::LvtObservation o;
      o.unit_id = u.id;
      o.placement = placement;
      o.table_step = table_step;
      o.table_angle_rad = 2.0 * kPi * static_cast<double>(table_step) /
                          static_cast<double>(plan.table_steps_per_rev);
      o.encoder_count = count;
      o.mirror_angle_rad = static_cast<double>(count) / counts_per_rad;
      o.marker_id = marker;
      o.image_su = m.mean_su;
      o.image_std_su = m.std_su;
      o.intensity = m.intensity;
      o.sample_count = m.samples;
      markers_rejected_ += static_cast<std::uint64_t>(m.rejected);
      observations_.push_back(o);
    }
  }
  return WaitResult::Ok();
}

io::CalibrationData Calibrator::DataFile() const {
  const config::LabConfig& lab = ctx_.lab();
  io::CalibrationData data;
  data.metadata.lab_name = lab.name;
  data.metadata.generator = "lvt-calibrator " + ctx_.CurrentStatus().version;
  data.metadata.table_steps_per_rev = options_.plan.table_steps_per_rev;
  data.metadata.frames_per_observation = options_.plan.frames_per_step;
  data.metadata.structure_reference =
      "lab config [[body]] \"" + options_.plan.structure_body + "\"";
  data.metadata.extra["x_plan"] = options_.plan.name;
  for (const config::UnitConfig& u : lab.units)
    data.units.push_back({u.id, u.camera, u.mirror_drive.encoder_counts_per_rev, u.frame_rate_hz});
  const config::BodyConfig* body = FindBody(lab, options_.plan.structure_body);
  for (std::size_t i = 0; body != nullptr && i < body->marker_ids.size(); ++i)
    data.structure.push_back({body->marker_ids[i], body->markers_m[i]});
  for (const MeasuredDistance& d : options_.plan.distances)
    data.structure_distances.push_back({d.marker_a, d.marker_b, d.distance_m, d.std_m});
  data.lvt = observations_;
  return data;
}

bool Calibrator::RepublishLatest() {
  const std::optional<ResultSummary> latest = LatestPublished(options_.output_dir);
  if (!latest) return false;
  // Every unit's sample first: all of them are served again, or none.
  std::vector<std::unique_ptr<wire::UnitCalibrationSample>> samples;
  for (int id : latest->units) {
    const std::string internal =
        (latest->folder / ("unit" + std::to_string(id) + "-internal.json")).string();
    const std::string lvt = (latest->folder / ("unit" + std::to_string(id) + "-lvt.json")).string();
    wire::LoadedUnitCalibration files = wire::LoadUnitCalibrationFiles(id, internal, lvt);
    files.data.version = latest->version;
    std::string error;
    auto sample = std::make_unique<wire::UnitCalibrationSample>();
    if (!files.ok || !wire::ToSample(files.data, *sample, error)) {
      ctx_.log().error("calibration v{} in {} not served again: unit {}: {}",
                       latest->version,
                       latest->folder.string(),
                       id,
                       files.ok ? error : files.error);
      return false;
    }
    samples.push_back(std::move(sample));
  }
  for (const auto& sample : samples) {
    std::string error;
    if (!link_.Publish(sample->sample(), error)) {
      ctx_.log().error("calibration v{}: UnitCalibration write: {}", latest->version, error);
      return false;
    }
  }
  ctx_.log().info("serving calibration v{} from {} ({} unit(s))",
                  latest->version,
                  latest->folder.string(),
                  samples.size());
  return true;
}

RunOutcome Calibrator::Run() {
  const CalibrationPlan& plan = options_.plan;
  RunOutcome outcome;
  started_ = std::chrono::steady_clock::now();
  const auto fail = [&](const WaitResult& r) {
    outcome.error = r.error;
    ctx_.log().error("calibration run stopped: {}", r.error);
    return outcome;
  };
  ctx_.SetRunning("calibrating (" + plan.name + "): waiting for the units");
  if (WaitResult r = link_.WaitForUnits(timeout()); !r.ok) return fail(r);
  for (std::size_t k = 0; k < plan.placements.size(); ++k) {
    Progress("placing the structure at rig placement " + std::to_string(plan.placements[k]));
    if (WaitResult r = link_.PlaceStructure(static_cast<unsigned>(plan.placements[k]), timeout());
        !r.ok)
      return fail(r);
    // Look for the structure with the table at the angle nearest its reference, where the
    // LEDs face the units most (thesis table 4.2 faces them at angle 0), then turn it.
    std::size_t acquire_at = 0;
    for (std::size_t j = 1; j < plan.table_angles_rad.size(); ++j)
      if (std::abs(plan.table_angles_rad[j]) < std::abs(plan.table_angles_rad[acquire_at]))
        acquire_at = j;
    for (std::size_t n = 0; n < plan.table_angles_rad.size(); ++n) {
      const std::size_t j = n == 0 ? acquire_at : (n <= acquire_at ? n - 1 : n);
      const double angle = plan.table_angles_rad[j];
      const std::int64_t table_step =
          std::llround(angle / (2.0 * kPi) * static_cast<double>(plan.table_steps_per_rev));
      const double table_angle = 2.0 * kPi * static_cast<double>(table_step) /
                                 static_cast<double>(plan.table_steps_per_rev);
      if (WaitResult r = link_.TurnTable(table_angle, timeout()); !r.ok) return fail(r);
      table_angle_rad_ = table_angle;
      std::set<int> to_scan;
      for (int id : unit_ids_) {
        const bool found = n > 0 && aims_.count(id) && aims_[id].found;
        const bool turned_since = !scanned_at_table_rad_.count(id) ||
                                  std::abs(std::remainder(table_angle - scanned_at_table_rad_[id],
                                                          2.0 * kPi)) > kRescanTableTurnRad;
        if (n == 0 || (!found && turned_since)) to_scan.insert(id);
      }
      if (n == 0) {
        scanned_at_table_rad_.clear();
        for (auto& [id, aim] : aims_) aim.found = false;
      }
      if (WaitResult r = to_scan.empty() ? Recentre() : Acquire(static_cast<int>(k), to_scan);
          !r.ok)
        return fail(r);
      for (double offset : plan.mirror_offsets_rad) {
        Progress("placement " + std::to_string(k + 1) + ", table " +
                 std::to_string(std::lround(angle * 180.0 / kPi)) + " deg, mirror offset " +
                 std::to_string(std::lround(offset * 180.0 / kPi)) + " deg");
        if (WaitResult r = ObserveStep(static_cast<int>(k), table_step, offset); !r.ok)
          return fail(r);
      }
    }
  }
  link_.PlaceStructure(kRemoveStructure, timeout());
  link_.HoldMirrors();
  outcome.collected = true;

  // The result: the folder v<N>, solved there, published, and calibration.json written last.
  ResultSummary& s = outcome.result;
  s.version = NextVersion(options_.output_dir);
  s.plan_name = plan.name;
  s.lab_name = ctx_.lab().name;
  s.software_version = ctx_.CurrentStatus().version;
  s.units = unit_ids_;
  s.steps = steps_done_;
  s.observations_collected = static_cast<int>(observations_.size());
  s.collect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  s.frames = link_.frames_taken();
  s.window_restarts = link_.restarts();
  s.samples_rejected = markers_rejected_;
  const fs::path folder = VersionFolder(options_.output_dir, s.version);
  s.folder = folder;
  std::error_code ec;
  fs::create_directories(folder, ec);
  const fs::path data_path = folder / "calibration-data.txt";
  if (const io::IoStatus w = io::WriteCalibrationData(DataFile(), data_path); !w.ok) {
    outcome.error = w.ToString();
    return outcome;
  }
  {
    std::ifstream in(data_path, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    s.input_digest = config::ConfigHash(bytes.str());
  }
  fs::copy_file(plan.path, folder / "plan.toml", fs::copy_options::overwrite_existing, ec);
  SolveRequest solve;
  solve.lvt_tool = options_.lvt_tool;
  solve.folder = folder;
  solve.harmonic = plan.harmonic;
  solve.harmonic_cycles = plan.harmonic_cycles;
  for (const config::UnitConfig& u : ctx_.lab().units) {
    const fs::path copy = folder / ("unit" + std::to_string(u.id) + "-internal.json");
    fs::copy_file(u.internal_calibration, copy, fs::copy_options::overwrite_existing, ec);
    solve.internal_files.push_back(copy);
  }
  ctx_.SetRunning("calibrating (" + plan.name + "): solving " +
                  std::to_string(observations_.size()) + " observations");
  const bool solved = Solve(solve, s);
  const bool verdict_ok =
      solved && std::find(plan.publish_verdicts.begin(), plan.publish_verdicts.end(), s.verdict) !=
                    plan.publish_verdicts.end();
  if (solved)
    s.poorly_determined = PoorlyDetermined(
        folder,
        unit_ids_,
        {plan.max_rotation_sigma_rad, plan.max_position_sigma_m, plan.max_gamma_sigma_rad});
  const bool accepted = verdict_ok && s.poorly_determined.empty();
  if (!solved)
    s.not_published = s.reason;
  else if (!verdict_ok)
    s.not_published = "verdict \"" + s.verdict + "\" is not in the plan's publish_verdicts";
  else if (!accepted)
    s.not_published = std::to_string(s.poorly_determined.size()) +
                      " parameter(s) above the plan's max_*_sigma limits, e.g. " +
                      s.poorly_determined.front() +
                      " (more placements, table angles or mirror angles determine them)";
  s.published = false;
  if (accepted) {
    // Every unit's sample is made before any is written: a unit that fails leaves all of
    // them unpublished, never a mix of old and new calibrations.
    std::vector<std::unique_ptr<wire::UnitCalibrationSample>> samples;
    for (int id : unit_ids_) {
      wire::LoadedUnitCalibration files = wire::LoadUnitCalibrationFiles(
          id,
          (folder / ("unit" + std::to_string(id) + "-internal.json")).string(),
          (folder / ("unit" + std::to_string(id) + "-lvt.json")).string());
      files.data.version = s.version;
      files.data.t_created_ns = runtime::LabClockNs();
      std::string error;
      auto sample = std::make_unique<wire::UnitCalibrationSample>();
      if (!files.ok || !wire::ToSample(files.data, *sample, error)) {
        s.not_published = "unit " + std::to_string(id) + ": " + (files.ok ? error : files.error);
        samples.clear();
        break;
      }
      samples.push_back(std::move(sample));
    }
    // The folder says "published" before the samples go out: a calibrator killed between the
    // two publishes it when it starts again (RepublishLatest), so the record and the lab agree.
    s.published = !samples.empty();
    if (const std::string e = WriteSummary(s, options_.output_dir, false); !e.empty()) {
      outcome.error = e;
      return outcome;
    }
    for (const auto& sample : samples) {
      std::string error;
      if (!link_.Publish(sample->sample(), error)) {
        s.published = false;
        s.not_published = "UnitCalibration write: " + error;
      }
    }
    // The running services have it before the run is declared over (and `lvt calibrate`
    // stops them).
    if (s.published) link_.WaitForCalibrationAcks(std::chrono::seconds(5));
  }
  if (const std::string e = WriteSummary(s, options_.output_dir, true); !e.empty())
    outcome.error = e;
  ctx_.log().info(
      "calibration v{} in {}: verdict {}, rms {:.3f} SU over {} observations ({} outliers); {}",
      s.version,
      folder.string(),
      s.verdict,
      s.rms_su,
      s.observations,
      s.outliers,
      s.published ? "published" : "not published: " + s.not_published);
  return outcome;
}

std::string Calibrator::RunVerify() {
  const CalibrationPlan& plan = options_.plan;
  started_ = std::chrono::steady_clock::now();
  ctx_.SetRunning("verifying (" + plan.name + "): waiting for the units");
  if (WaitResult r = link_.WaitForUnits(timeout()); !r.ok) return r.error;
  nlohmann::json positions = nlohmann::json::array();
  for (std::size_t k = 0; k < plan.placements.size(); ++k) {
    const int placement = plan.placements[k];
    Progress("structure at rig placement " + std::to_string(placement));
    if (WaitResult r = link_.PlaceStructure(static_cast<unsigned>(placement), timeout()); !r.ok)
      return r.error;
    if (WaitResult r = link_.TurnTable(0.0, timeout()); !r.ok) return r.error;
    table_angle_rad_ = 0.0;
    for (auto& [id, aim] : aims_) aim.found = false;
    if (WaitResult r =
            Acquire(static_cast<int>(k), std::set<int>(unit_ids_.begin(), unit_ids_.end()));
        !r.ok)
      return r.error;
    std::map<int, double> hold;
    for (const auto& [id, aim] : aims_)
      if (aim.found) hold[id] = aim.angle_rad;
    nlohmann::json entry = {{"placement", placement}, {"units_aimed", hold.size()}};
    std::vector<PoseSample> poses;
    if (!hold.empty()) {
      if (WaitResult r = link_.MoveMirrors(hold, plan.settle_s, timeout()); !r.ok) return r.error;
      if (WaitResult r = link_.ObservePoses(
              plan.structure_body, plan.frames_per_step, poses, timeout(plan.frames_per_step));
          !r.ok)
        return r.error;
    }
    std::vector<Eigen::Matrix3d> rotations;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum_sq = Eigen::Vector3d::Zero();
    double rms = 0.0;
    for (const PoseSample& p : poses) {
      if (!p.valid) continue;
      rotations.push_back(p.rotation);
      sum += p.translation_m;
      sum_sq += p.translation_m.cwiseProduct(p.translation_m);
      rms += p.rms_residual_m;
    }
    const double n = static_cast<double>(rotations.size());
    entry["poses_valid"] = rotations.size();
    entry["poses_invalid"] = poses.size() - rotations.size();
    if (!poses.empty()) {
      entry["t_start_ns"] = poses.front().t_ns;
      entry["t_end_ns"] = poses.back().t_ns;
    }
    if (n > 0) {
      const Eigen::Vector3d mean = sum / n;
      const Eigen::Matrix3d r = MeanRotation(rotations);
      const Eigen::Vector3d var =
          n > 1 ? ((sum_sq - sum.cwiseProduct(sum) / n) / (n - 1.0)).cwiseMax(0.0).eval()
                : Eigen::Vector3d::Zero().eval();
      entry["rotation"] = {
          r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
      entry["translation_m"] = {mean.x(), mean.y(), mean.z()};
      entry["position_std_m"] = {std::sqrt(var.x()), std::sqrt(var.y()), std::sqrt(var.z())};
      entry["rms_residual_m"] = rms / n;
    }
    positions.push_back(entry);
    ++steps_done_;
  }
  link_.PlaceStructure(kRemoveStructure, timeout());
  link_.HoldMirrors();
  const nlohmann::json result = {
      {"plan", plan.name},
      {"lab", ctx_.lab().name},
      {"body", plan.structure_body},
      {"frames_per_position", plan.frames_per_step},
      {"software_version", ctx_.CurrentStatus().version},
      {"duration_s",
       std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count()},
      {"positions", positions}};
  const fs::path file = options_.output_dir / "verification.json";
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << result.dump(2) << "\n";
    if (!out) return tmp.string() + ": cannot write";
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) return file.string() + ": " + ec.message();
  ctx_.log().info("verification of {} placements in {}", plan.placements.size(), file.string());
  return {};
}

}  // namespace lvt::calibrator
