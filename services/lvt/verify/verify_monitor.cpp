#include "verify/verify_monitor.h"

#include <algorithm>

#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "geometry/row_major.h"
#include "runtime/service.h"
#include "tracker_wire.h"
#include "true_tracker.h"

namespace lvt::cli {
namespace {

// Deep enough for a few seconds of every topic between two passes of a loaded machine.
dds::QosOptions Deep() {
  dds::QosOptions qos;
  qos.history_depth = 2000;
  return qos;
}

}  // namespace

struct VerifyMonitor::Readers {
  Readers(int domain, const std::string& profile)
      : participant(domain,
                    dds::ChooseProfile(profile.empty() ? std::string() : "file://" + profile)),
        truth_topic(participant),
        frame_topic(participant),
        mirror_topic(participant),
        truth(participant, truth_topic, Deep()),
        frames(participant, frame_topic, Deep()),
        mirrors(participant, mirror_topic, Deep()) {}
  dds::Participant participant;
  dds::Topic<lvt_GroundTruth> truth_topic;
  dds::Topic<lvt_CameraFrame> frame_topic;
  dds::Topic<lvt_MirrorState> mirror_topic;
  dds::Reader<lvt_GroundTruth> truth;
  dds::Reader<lvt_CameraFrame> frames;
  dds::Reader<lvt_MirrorState> mirrors;
};

VerifyMonitor::VerifyMonitor(int domain,
                             const std::string& cyclonedds_profile,
                             const sim::Lab& truth_lab,
                             tracker::TrackerCore& true_tracker,
                             std::string body,
                             std::set<int> body_marker_ids)
    : truth_lab_(truth_lab),
      true_tracker_(true_tracker),
      body_(std::move(body)),
      ids_(std::move(body_marker_ids)),
      readers_(std::make_unique<Readers>(domain, cyclonedds_profile)) {}

VerifyMonitor::~VerifyMonitor() = default;

void VerifyMonitor::Poll() {
  constexpr int kBatch = 512;
  for (const auto& s : readers_->truth.Take(kBatch)) {
    if (!s.valid()) continue;
    std::map<int, Eigen::Vector3d> markers;
    for (const auto& m : dds::ViewSequence(s.data.markers))
      if (ids_.count(m.marker_id)) markers[m.marker_id] = geometry::FromArray(m.position_m);
    if (markers.empty()) continue;
    const bool same = !truth_.empty() && truth_.back().markers.size() == markers.size() &&
                      std::equal(markers.begin(),
                                 markers.end(),
                                 truth_.back().markers.begin(),
                                 [](const auto& a, const auto& b) {
                                   return a.first == b.first && (a.second - b.second).norm() < 1e-9;
                                 });
    if (same) {
      truth_.back().t_last_ns = s.data.t_ns;
    } else {
      truth_.push_back({s.data.t_ns, s.data.t_ns, std::move(markers)});
    }
  }
  for (const auto& s : readers_->frames.Take(kBatch)) {
    if (!s.valid() || !truth_lab_.has_unit(s.data.unit_id)) continue;
    true_tracker_.AddFrame(TrueCalibrationInput(s.data, truth_lab_.unit(s.data.unit_id).sensor()));
  }
  for (const auto& s : readers_->mirrors.Take(kBatch)) {
    if (!s.valid()) continue;
    std::vector<std::pair<std::int64_t, double>> samples;
    tracker::MirrorSamplesFromState(s.data, samples);
    true_tracker_.AddMirrorSamples(s.data.unit_id, samples);
  }
  Keep(true_tracker_.Poll(runtime::LabClockNs()));
}

const TruthSpan* VerifyMonitor::TruthDuring(std::int64_t t0_ns, std::int64_t t1_ns) const {
  const TruthSpan* best = nullptr;
  std::int64_t best_overlap = -1;
  for (const TruthSpan& span : truth_) {
    const std::int64_t overlap = std::min(t1_ns, span.t_last_ns) - std::max(t0_ns, span.t_first_ns);
    if (overlap >= 0 && overlap > best_overlap) {
      best = &span;
      best_overlap = overlap;
    }
  }
  return best;
}

void VerifyMonitor::Flush() { Keep(true_tracker_.Flush()); }

void VerifyMonitor::Keep(const std::vector<tracker::Solution>& solutions) {
  for (const tracker::Solution& s : solutions)
    for (const tracker::BodySolution& b : s.bodies)
      if (b.valid && b.name == body_) true_poses_.push_back({s.t_ns, b.global_from_body});
}

}  // namespace lvt::cli
