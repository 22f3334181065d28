#include "demo/scoring.h"

#include <algorithm>
#include <cmath>

#include "evaluation/truth_fit.h"

namespace lvt::demo {

using evaluation::AngleDeg;
using evaluation::DistanceMm;

struct LiveScore::ErrorSamples {
  std::vector<double> error, error_true, error_clean, error_true_clean, error_all;
  std::vector<double> body_position, body_orientation, body_position_true, body_orientation_true;
};

LiveScore::LiveScore(const geometry::RigidTransform& sim_from_estimated,
                     std::set<int> tracked,
                     std::map<std::string, BodyModel> bodies)
    : sim_from_estimated_(sim_from_estimated),
      tracked_(std::move(tracked)),
      bodies_(std::move(bodies)) {}

void LiveScore::AddTruth(TruthInstant truth) {
  for (const auto& [id, t] : truth.pulse_ns) pulse_to_instant_[{id, t}] = truth.t_ns;
  truths_[truth.t_ns] = std::move(truth);
}

void LiveScore::AddEstimated(std::int64_t instant_ns, SolvedInstant solved) {
  // The running figure only; Score() recomputes the error over the instants the true
  // calibration's solution has too.
  for (const auto& [id, position] : solved.markers) {
    const auto instant = pulse_to_instant_.find({id, solved.pulse_ns.at(id)});
    if (instant == pulse_to_instant_.end()) continue;
    const TruthInstant& truth = truths_.at(instant->second);
    if (auto t = truth.markers.find(id); t != truth.markers.end()) {
      running_error_sum_mm_ += DistanceMm(sim_from_estimated_.Apply(position), t->second);
      ++running_error_n_;
    }
  }
  estimated_[instant_ns] = std::move(solved);
}

void LiveScore::AddEstimatedBody(std::int64_t instant_ns,
                                 const std::string& name,
                                 const geometry::RigidTransform& pose) {
  pending_bodies_[instant_ns][name] = pose;
  ++poses_valid_[name];
}

void LiveScore::AddTrue(SolvedInstant solved) { true_.push_back(std::move(solved)); }

double LiveScore::running_error_mean_mm() const {
  return running_error_n_ > 0 ? running_error_sum_mm_ / running_error_n_ : std::nan("");
}

std::optional<std::int64_t> LiveScore::InstantOf(const SolvedInstant& s) const {
  for (const auto& [id, t] : s.pulse_ns) {
    if (auto it = pulse_to_instant_.find({id, t}); it != pulse_to_instant_.end()) return it->second;
  }
  return std::nullopt;
}

LiveScores LiveScore::Score(const std::vector<int>& units) {
  // Each solution's instant, from its markers' pulse times; the poses join their instant.
  std::map<std::int64_t, const SolvedInstant*> estimated_at, true_at;
  for (auto& [instant_ns, s] : estimated_) {
    if (auto b = pending_bodies_.find(instant_ns); b != pending_bodies_.end()) {
      for (const auto& [name, pose] : b->second) s.bodies[name] = pose;
    }
    if (const auto t = InstantOf(s)) estimated_at[*t] = &s;
  }
  for (const SolvedInstant& s : true_) {
    if (const auto t = InstantOf(s)) true_at[*t] = &s;
  }
  LiveScores scores;
  scores.poses_valid = poses_valid_;
  scores.poses_withheld = poses_withheld_;
  ErrorSamples samples;
  for (const auto& [t, truth] : truths_) {
    const auto e = estimated_at.find(t);
    const auto tr = true_at.find(t);
    const SolvedInstant* estimated = e == estimated_at.end() ? nullptr : e->second;
    const SolvedInstant* true_solution = tr == true_at.end() ? nullptr : tr->second;
    ScoreMarkers(truth, estimated, true_solution, scores.markers, samples);
    if (estimated != nullptr && true_solution != nullptr)
      ScoreBodies(truth, *estimated, *true_solution, samples);
  }
  scores.truth_frames = truths_.size();
  scores.solutions = estimated_.size();
  scores.solutions_true_calibration = true_.size();
  scores.error_mm = evaluation::Summarise(samples.error);
  scores.error_mm_true = evaluation::Summarise(samples.error_true);
  scores.error_mm_no_reflection = evaluation::Summarise(samples.error_clean);
  scores.error_mm_no_reflection_true = evaluation::Summarise(samples.error_true_clean);
  scores.error_mm_every_tracked_marker = evaluation::Summarise(samples.error_all);
  scores.body_position_mm = evaluation::Summarise(samples.body_position);
  scores.body_position_mm_true = evaluation::Summarise(samples.body_position_true);
  scores.body_orientation_deg = evaluation::Summarise(samples.body_orientation);
  scores.body_orientation_deg_true = evaluation::Summarise(samples.body_orientation_true);
  for (int unit : units) scores.mirrors.push_back(ScoreMirror(unit));
  return scores;
}

void LiveScore::ScoreMarkers(const TruthInstant& truth,
                             const SolvedInstant* estimated,
                             const SolvedInstant* true_solution,
                             MarkerCounts& counts,
                             ErrorSamples& samples) const {
  const auto find = [](const SolvedInstant* s, int id) -> const Eigen::Vector3d* {
    if (s == nullptr) return nullptr;
    const auto it = s->markers.find(id);
    return it == s->markers.end() ? nullptr : &it->second;
  };
  for (const auto& [id, position] : truth.markers) {
    int units_seeing = 0;
    for (const auto& [unit, seen] : truth.direct) units_seeing += seen.count(id) ? 1 : 0;
    const bool two = units_seeing >= 2;
    const bool reflected = truth.reflected.count(id) > 0;
    const Eigen::Vector3d* est = find(estimated, id);
    const Eigen::Vector3d* tru = find(true_solution, id);
    if (two && !reflected) {
      ++counts.visible_to_two_no_reflection;
      if (est != nullptr) ++counts.tracked_no_reflection;
      if (tru != nullptr) ++counts.tracked_no_reflection_true_calibration;
    }
    if (two) {
      ++counts.visible_to_two;
      if (est != nullptr) {
        ++counts.tracked;
      } else if (estimated == nullptr) {
        ++counts.missed_no_solution;
      } else {
        const auto verdict = estimated->not_ok.find(id);
        ++counts.missed_by_verdict[verdict != estimated->not_ok.end() ? verdict->second
                                                                      : "not_reconstructed"];
        if (reflected) ++counts.missed_reflection_reached;
      }
    }
    if (est != nullptr)
      samples.error_all.push_back(DistanceMm(sim_from_estimated_.Apply(*est), position));
    if (est == nullptr || tru == nullptr) continue;  // the same frames only
    samples.error.push_back(DistanceMm(sim_from_estimated_.Apply(*est), position));
    samples.error_true.push_back(DistanceMm(*tru, position));
    if (!reflected) {
      samples.error_clean.push_back(samples.error.back());
      samples.error_true_clean.push_back(samples.error_true.back());
    }
  }
}

void LiveScore::ScoreBodies(const TruthInstant& truth,
                            const SolvedInstant& estimated,
                            const SolvedInstant& true_solution,
                            ErrorSamples& samples) const {
  for (const auto& [name, pose] : estimated.bodies) {
    const auto true_pose = true_solution.bodies.find(name);
    const auto model = bodies_.find(name);
    if (true_pose == true_solution.bodies.end() || model == bodies_.end()) continue;
    // The body's truth as its marker model defines it (evaluation/truth_fit.h).
    const auto truth_pose = evaluation::FitModelToTruth(model->second, truth.markers);
    if (!truth_pose) continue;
    const geometry::RigidTransform est_sim = sim_from_estimated_ * pose;
    samples.body_position.push_back(DistanceMm(est_sim.translation, truth_pose->translation));
    samples.body_orientation.push_back(AngleDeg(est_sim.rotation, truth_pose->rotation));
    samples.body_position_true.push_back(
        DistanceMm(true_pose->second.translation, truth_pose->translation));
    samples.body_orientation_true.push_back(
        AngleDeg(true_pose->second.rotation, truth_pose->rotation));
  }
}

// A frame counts as in view when no tracked marker the unit could see, unobstructed, fell
// off its detector; the motion is from second differences of the true angle.
MirrorScore LiveScore::ScoreMirror(int unit) const {
  MirrorScore score;
  score.unit_id = unit;
  const auto tracked = [&](int id) { return tracked_.empty() || tracked_.count(id) > 0; };
  std::vector<std::pair<std::int64_t, double>> angles;
  for (const auto& [t, truth] : truths_) {
    if (auto a = truth.mirror_angle_rad.find(unit); a != truth.mirror_angle_rad.end())
      angles.emplace_back(t, a->second);
    if (!truth.subject_in_area) continue;
    const auto off = truth.out_of_field.find(unit);
    const auto seen = truth.direct.find(unit);
    const bool any_off = off != truth.out_of_field.end() &&
                         std::any_of(off->second.begin(), off->second.end(), tracked);
    const bool any_seen = seen != truth.direct.end() &&
                          std::any_of(seen->second.begin(), seen->second.end(), tracked);
    if (!any_off && !any_seen) continue;  // every tracked marker hidden from this unit
    ++score.frames;
    if (!any_off) ++score.frames_all_tracked_in_view;
    if (any_seen) ++score.frames_some_tracked_seen;
  }
  for (std::size_t i = 2; i < angles.size(); ++i) {
    const double dt1 = (angles[i].first - angles[i - 1].first) * 1e-9;
    const double dt0 = (angles[i - 1].first - angles[i - 2].first) * 1e-9;
    if (dt1 <= 0 || dt0 <= 0) continue;
    const double v1 = (angles[i].second - angles[i - 1].second) / dt1;
    const double v0 = (angles[i - 1].second - angles[i - 2].second) / dt0;
    score.peak_speed_rad_s = std::max(score.peak_speed_rad_s, std::abs(v1));
    score.peak_accel_rad_s2 =
        std::max(score.peak_accel_rad_s2, std::abs(v1 - v0) / (0.5 * (dt0 + dt1)));
  }
  return score;
}

}  // namespace lvt::demo
