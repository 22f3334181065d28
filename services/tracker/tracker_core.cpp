// TrackerCore's intake (tracker_core.h): calibrations, mirror samples and frames, grouped into
// instants that are solved when complete or overdue. The solve itself is tracker_solve.cpp.
#include "tracker_core.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace lvt::tracker {
namespace {

bool Orthonormal(const Eigen::Matrix3d& m) {
  return m.allFinite() && (m * m.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-6;
}

}  // namespace

bool TrackerOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* message) {
    if (why) *why = message;
    return false;
  };
  if (grouping_tolerance_ns <= 0) return fail("grouping_tolerance_ns must be > 0");
  if (max_wait_ns < 0) return fail("max_wait_ns must be >= 0");
  if (max_wait_wall_ns < max_wait_ns) return fail("max_wait_wall_ns must be >= max_wait_ns");
  if (max_extrapolation_ns < 0) return fail("max_extrapolation_ns must be >= 0");
  if (!(max_skew_normalized > 0.0)) return fail("max_skew_normalized must be > 0");
  if (min_rays < 2) return fail("min_rays must be >= 2 (one ray fixes no depth)");
  if (min_points_for_fit < 3) return fail("min_points_for_fit must be >= 3");
  if (!(max_point_fit_rms_m > 0.0)) return fail("max_point_fit_rms_m must be > 0");
  if (!(body_marker_gate_chi2 > 0.0)) return fail("body_marker_gate_chi2 must be > 0");
  if (!(body_consistency_sigmas > 0.0)) return fail("body_consistency_sigmas must be > 0");
  if (min_direct_observations < 4) return fail("min_direct_observations must be >= 4");
  if (!(max_direct_rms_m > 0.0)) return fail("max_direct_rms_m must be > 0");
  if (!(image_noise_normalized > 0.0)) return fail("image_noise_normalized must be > 0");
  if (!(max_rotation_std_rad > 0.0) || !(max_translation_std_m > 0.0))
    return fail("max_rotation_std_rad and max_translation_std_m must be > 0");
  if (mirror_history_ns <= 0) return fail("mirror_history_ns must be > 0");
  if (led_axis_max_age_ns < 0) return fail("led_axis_max_age_ns must be >= 0");
  if (!(max_reflection_shift_m > 0.0)) return fail("max_reflection_shift_m must be > 0");
  if (!(reflection_skew_margin_sigmas >= 0.0))
    return fail("reflection_skew_margin_sigmas must be >= 0");
  if (max_pending_instants < 1) return fail("max_pending_instants must be >= 1");
  return true;
}

AngleEstimate InterpolateAngle(const std::deque<std::pair<std::int64_t, double>>& samples,
                               std::int64_t t_ns,
                               std::int64_t max_extrapolation_ns) {
  AngleEstimate out;
  if (samples.empty()) return out;
  auto extrapolate = [&](const std::pair<std::int64_t, double>& end,
                         const std::pair<std::int64_t, double>* other) {
    if (std::llabs(t_ns - end.first) > max_extrapolation_ns) return;
    out.available = true;
    out.extrapolated = true;
    out.encoder_angle_rad = end.second;
    if (other != nullptr && other->first != end.first) {
      const double rate =
          (end.second - other->second) / static_cast<double>(end.first - other->first);
      out.encoder_angle_rad += rate * static_cast<double>(t_ns - end.first);
    }
  };
  if (t_ns < samples.front().first) {
    extrapolate(samples.front(), samples.size() > 1 ? &samples[1] : nullptr);
    return out;
  }
  if (t_ns > samples.back().first) {
    extrapolate(samples.back(), samples.size() > 1 ? &samples[samples.size() - 2] : nullptr);
    return out;
  }
  // First sample at or after t.
  const auto after =
      std::lower_bound(samples.begin(), samples.end(), t_ns, [](const auto& s, std::int64_t t) {
        return s.first < t;
      });
  out.available = true;
  if (after->first == t_ns || after == samples.begin()) {
    out.encoder_angle_rad = after->second;
    return out;
  }
  const auto before = std::prev(after);
  const double f =
      static_cast<double>(t_ns - before->first) / static_cast<double>(after->first - before->first);
  out.encoder_angle_rad = before->second + f * (after->second - before->second);
  return out;
}

TrackerCore::TrackerCore(TrackerOptions options, std::vector<BodyDefinition> bodies)
    : options_(options),
      bodies_(std::move(bodies)),
      tracks_(bodies_.size()),
      body_of_marker_(kMaxMarkerId + 1, {-1, -1}) {
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const BodyDefinition& body = bodies_[b];
    if (body.led_axes.size() != body.marker_ids.size()) continue;
    for (std::size_t k = 0; k < body.marker_ids.size(); ++k) {
      const int id = body.marker_ids[k];
      if (id >= 0 && id <= kMaxMarkerId)
        body_of_marker_[static_cast<std::size_t>(id)] = {static_cast<int>(b), static_cast<int>(k)};
    }
  }
}

bool TrackerCore::SetCalibration(int unit_id,
                                 const calibration::UnitModel& model,
                                 std::uint32_t version) {
  const bool finite = model.x_cm.allFinite() && model.x_om.allFinite() &&
                      std::isfinite(model.gamma_rad) && std::isfinite(model.encoder_zero_rad) &&
                      std::isfinite(model.encoder_harmonic_cos_rad) &&
                      std::isfinite(model.encoder_harmonic_sin_rad);
  if (unit_id < 1 || !finite || !Orthonormal(model.M_cm) || !Orthonormal(model.M_om)) {
    ++counters_.calibrations_refused;
    return false;
  }
  UnitState& unit = Unit(unit_id);
  unit.model = model;
  unit.version = version;
  return true;
}

void TrackerCore::RemoveCalibration(int unit_id) {
  auto it = units_.find(unit_id);
  if (it == units_.end()) return;
  it->second.model.reset();
  it->second.version = 0;
}

std::uint32_t TrackerCore::calibration_version(int unit_id) const {
  auto it = units_.find(unit_id);
  return it == units_.end() ? 0 : it->second.version;
}

void TrackerCore::AddMirrorSamples(
    int unit_id, const std::vector<std::pair<std::int64_t, double>>& t_ns_encoder_angle) {
  if (unit_id < 1) {
    counters_.mirror_samples_bad_unit += t_ns_encoder_angle.size();
    return;
  }
  UnitState& unit = Unit(unit_id);
  for (const auto& [t_ns, angle] : t_ns_encoder_angle) {
    if (!std::isfinite(angle)) {
      ++counters_.mirror_samples_non_finite;
      continue;
    }
    if (!unit.mirror.empty()) {
      const auto& newest = unit.mirror.back();
      // A state may repeat the newest sample (a controller that republishes); that is not
      // an error, but a different angle at the same or an earlier time is.
      if (t_ns == newest.first && angle == newest.second) continue;
      if (t_ns <= newest.first) {
        ++counters_.mirror_samples_non_monotonic;
        continue;
      }
    }
    unit.mirror.emplace_back(t_ns, angle);
  }
}

void TrackerCore::AddFrame(const FrameInput& input, std::int64_t received_ns) {
  if (input.unit_id < 1) {
    ++counters_.frames_bad_unit;
    return;
  }
  if (input.t_exposure_end_ns < input.t_exposure_start_ns) {
    ++counters_.frames_bad_time;
    return;
  }
  UnitState& unit = Unit(input.unit_id);
  unit.seen = true;
  if (!unit.model) {
    ++counters_.frames_uncalibrated;
    return;
  }
  if (input.t_exposure_start_ns <= unit.last_exposure_start_ns) {
    ++counters_.frames_non_monotonic;
    return;
  }
  const std::int64_t mid = MidExposure(input);
  const bool by_seq = options_.grouping == GroupingMode::kFrameSeq;
  if (solved_any_ && (by_seq ? input.frame_seq <= last_solved_seq_
                             : mid <= last_solved_t_ns_ + options_.grouping_tolerance_ns)) {
    // Its instant was already published; a late frame cannot change it.
    ++counters_.frames_late;
    unit.last_exposure_start_ns = input.t_exposure_start_ns;
    return;
  }
  unit.last_exposure_start_ns = input.t_exposure_start_ns;
  unit.newest_frame_mid_ns = mid;
  unit.newest_frame_seq = input.frame_seq;
  ++counters_.frames;

  FrameInput frame = input;
  frame.markers.clear();
  std::set<int> ids;
  for (const MarkerObservation& m : input.markers) {
    if (m.marker_id < 0 || m.marker_id > kMaxMarkerId) {
      ++counters_.markers_bad_id;
      continue;
    }
    if (!m.usable) continue;
    if (!m.normalized.allFinite()) {
      ++counters_.markers_non_finite;
      continue;
    }
    if (!ids.insert(m.marker_id).second) {
      ++counters_.markers_duplicate;
      continue;
    }
    frame.markers.push_back(m);
  }

  auto matches = [&](const Instant& instant) {
    if (instant.frames.count(frame.unit_id) != 0) return false;
    return by_seq ? instant.frame_seq == frame.frame_seq
                  : std::llabs(instant.t_ref_ns - mid) <= options_.grouping_tolerance_ns;
  };
  auto it = std::find_if(instants_.begin(), instants_.end(), matches);
  if (it == instants_.end()) {
    Instant instant;
    instant.t_ref_ns = mid;
    instant.frame_seq = frame.frame_seq;
    instant.t_newest_end_ns = frame.t_exposure_end_ns;
    instant.t_last_received_ns = received_ns;
    const auto pos = std::find_if(instants_.begin(), instants_.end(), [&](const Instant& i) {
      return by_seq ? i.frame_seq > frame.frame_seq : i.t_ref_ns > mid;
    });
    it = instants_.insert(pos, std::move(instant));
  }
  it->t_newest_end_ns = std::max(it->t_newest_end_ns, frame.t_exposure_end_ns);
  it->t_last_received_ns = std::max(it->t_last_received_ns, received_ns);
  newest_exposure_end_ns_ = std::max(newest_exposure_end_ns_, frame.t_exposure_end_ns);
  it->frames.emplace(frame.unit_id, std::move(frame));
}

void TrackerCore::SetUnitStale(int unit_id, bool stale) {
  if (unit_id < 1) return;
  Unit(unit_id).stale = stale;
}

bool TrackerCore::unit_stale(int unit_id) const {
  auto it = units_.find(unit_id);
  return it != units_.end() && it->second.stale;
}

std::vector<int> TrackerCore::known_units() const {
  std::vector<int> out;
  for (const auto& [id, unit] : units_) {
    if (unit.model || unit.stale || unit.seen) out.push_back(id);
  }
  return out;
}

bool TrackerCore::UnitLive(int /*unit_id*/, const UnitState& unit) const {
  // A unit is waited for once it has sent a frame: a calibrated camera that never started
  // must not add max_wait_ns to every instant (DDS deadlines only start with a first sample).
  return unit.model.has_value() && !unit.stale && unit.seen;
}

bool TrackerCore::MirrorCovers(const UnitState& unit, const FrameInput& frame) const {
  std::int64_t last = frame.t_exposure_end_ns;
  if (!frame.markers.empty()) {
    last = frame.markers.front().t_sample_ns;
    for (const MarkerObservation& m : frame.markers) last = std::max(last, m.t_sample_ns);
  }
  return !unit.mirror.empty() && unit.mirror.back().first >= last;
}

bool TrackerCore::Ready(const Instant& instant, std::int64_t now_ns, bool* forced) const {
  bool complete = true;
  const bool by_seq = options_.grouping == GroupingMode::kFrameSeq;
  for (const auto& [id, unit] : units_) {
    auto frame = instant.frames.find(id);
    if (frame != instant.frames.end()) {
      if (!MirrorCovers(unit, frame->second)) complete = false;
      continue;
    }
    if (!UnitLive(id, unit)) continue;
    // Frames of one unit arrive in order: once a newer one is here, this one is lost.
    const bool overtaken =
        by_seq ? unit.newest_frame_seq > instant.frame_seq
               : unit.newest_frame_mid_ns > instant.t_ref_ns + options_.grouping_tolerance_ns;
    if (!overtaken) complete = false;
  }
  *forced = !complete;
  return complete || newest_exposure_end_ns_ >= instant.t_newest_end_ns + options_.max_wait_ns ||
         now_ns >= instant.t_last_received_ns + options_.max_wait_wall_ns;
}

std::vector<Solution> TrackerCore::Poll(std::int64_t now_ns) {
  // The newest ready instant releases every older one too, so solutions leave in time order
  // and one slow instant cannot hold back those behind it for longer than its own wait.
  int last_ready = -1;
  std::vector<bool> forced(instants_.size(), true);
  for (std::size_t i = 0; i < instants_.size(); ++i) {
    bool f = true;
    if (Ready(instants_[i], now_ns, &f)) last_ready = static_cast<int>(i);
    forced[i] = f;
  }
  const int overflow = static_cast<int>(instants_.size()) - options_.max_pending_instants - 1;
  last_ready = std::max(last_ready, overflow);
  std::vector<Solution> out;
  for (int i = 0; i <= last_ready; ++i)
    out.push_back(
        Solve(instants_[static_cast<std::size_t>(i)], forced[static_cast<std::size_t>(i)]));
  if (last_ready >= 0) {
    const Instant& newest = instants_[static_cast<std::size_t>(last_ready)];
    last_solved_t_ns_ = std::max(last_solved_t_ns_, newest.t_ref_ns);
    last_solved_seq_ = std::max(last_solved_seq_, newest.frame_seq);
    solved_any_ = true;
    instants_.erase(instants_.begin(), instants_.begin() + last_ready + 1);
  }
  PruneMirrorSamples();
  return out;
}

std::vector<Solution> TrackerCore::Flush() {
  std::vector<Solution> out;
  for (const Instant& instant : instants_) {
    bool forced = true;
    Ready(instant, INT64_MAX, &forced);
    out.push_back(Solve(instant, forced));
    last_solved_t_ns_ = std::max(last_solved_t_ns_, instant.t_ref_ns);
    last_solved_seq_ = std::max(last_solved_seq_, instant.frame_seq);
    solved_any_ = true;
  }
  instants_.clear();
  PruneMirrorSamples();
  return out;
}

void TrackerCore::PruneMirrorSamples() {
  const std::int64_t reference = instants_.empty() ? last_solved_t_ns_ : instants_.front().t_ref_ns;
  if (reference == INT64_MIN) return;
  const std::int64_t keep_from = reference - options_.mirror_history_ns;
  for (auto& [id, unit] : units_) {
    while (unit.mirror.size() > 2 && unit.mirror[1].first < keep_from) unit.mirror.pop_front();
  }
}

}  // namespace lvt::tracker
