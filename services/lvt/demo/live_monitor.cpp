#include "demo/live_monitor.h"

#include <algorithm>
#include <iterator>
#include <set>
#include <span>

#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "geometry/row_major.h"
#include "runtime/service.h"
#include "tracker_wire.h"
#include "true_tracker.h"

namespace lvt::demo {
namespace {

using Clock = std::chrono::steady_clock;

// Deep enough for a few seconds of every topic between two passes of a loaded machine.
constexpr int kHistoryDepth = 2000;
constexpr int kTakeBatch = 512;

TruthInstant FromGroundTruth(const lvt_GroundTruth& g, const sim::SubjectSpec& area) {
  TruthInstant t;
  t.t_ns = g.t_ns;
  for (const auto& m : dds::ViewSequence(g.markers)) {
    t.markers[m.marker_id] = geometry::FromArray(m.position_m);
    t.pulse_ns[m.marker_id] = m.t_sample_ns;
  }
  for (const auto& v : dds::ViewSequence(g.views)) {
    for (auto id : dds::ViewSequence(v.direct_marker_ids)) t.direct[v.unit_id].insert(id);
    for (auto id : dds::ViewSequence(v.reflected_marker_ids)) t.reflected.insert(id);
    for (auto id : dds::ViewSequence(v.out_of_field_marker_ids))
      t.out_of_field[v.unit_id].insert(id);
  }
  for (const auto& m : dds::ViewSequence(g.mirrors)) t.mirror_angle_rad[m.unit_id] = m.angle_rad;
  if (!t.markers.empty()) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& [id, p] : t.markers) centroid += p;
    centroid /= static_cast<double>(t.markers.size());
    // Over the area, with a quarter metre of the body's own width across it (the sprint
    // path runs along the area's edge, 3 m from the units).
    constexpr double kBodyHalfWidthM = 0.25;
    t.subject_in_area = centroid.x() >= area.area_min_m.x() &&
                        centroid.x() <= area.area_max_m.x() &&
                        centroid.y() >= area.area_min_m.y() - kBodyHalfWidthM &&
                        centroid.y() <= area.area_max_m.y() + kBodyHalfWidthM;
  }
  return t;
}

SolvedInstant FromMarkers3D(const lvt_Markers3D& s) {
  SolvedInstant solved;
  for (const auto& m : dds::ViewSequence(s.markers)) {
    solved.pulse_ns[m.marker_id] = m.t_sample_ns;
    if (m.quality == lvt_POINT_OK) {
      solved.markers[m.marker_id] = geometry::FromArray(m.position_m);
    } else {
      solved.not_ok[m.marker_id] = m.quality == lvt_POINT_HIGH_SKEW          ? "high_skew"
                                   : m.quality == lvt_POINT_REJECTED_BY_BODY ? "rejected_by_body"
                                   : m.quality == lvt_POINT_REFLECTION_UNCORRECTED
                                       ? "reflection_uncorrected"
                                       : "extrapolated";
    }
  }
  return solved;
}

SolvedInstant FromSolution(const tracker::Solution& s) {
  SolvedInstant out;
  for (const tracker::MarkerSolution& m : s.markers) {
    if (m.quality != tracker::kPointOk) continue;
    out.markers[m.marker_id] = m.position_m;
    out.pulse_ns[m.marker_id] = m.t_sample_ns;
  }
  for (const tracker::BodySolution& b : s.bodies) {
    if (b.valid) out.bodies[b.name] = b.global_from_body;
  }
  return out;
}

// The units whose rays are in some POINT_OK marker of the solution.
std::set<int> UnitsInSolution(const lvt_Markers3D& s) {
  std::set<int> units;
  for (const auto& m : dds::ViewSequence(s.markers)) {
    if (m.quality != lvt_POINT_OK) continue;
    for (auto u : dds::ViewSequence(m.unit_ids)) units.insert(u);
  }
  return units;
}

dds::QosOptions Deep(double rate_hz = 0.0) {
  dds::QosOptions qos;
  qos.history_depth = kHistoryDepth;
  qos.rate_hz = rate_hz;
  return qos;
}

}  // namespace

struct LiveMonitor::Readers {
  explicit Readers(const MonitorSetup& setup)
      : participant(setup.domain,
                    dds::ChooseProfile(setup.cyclonedds_profile.empty()
                                           ? std::string()
                                           : "file://" + setup.cyclonedds_profile)),
        truth_topic(participant),
        markers_topic(participant),
        pose_topic(participant),
        frame_topic(participant),
        mirror_topic(participant),
        command_topic(participant),
        truth(participant, truth_topic, Deep()),
        markers(participant, markers_topic, Deep()),
        poses(participant, pose_topic, Deep()),
        frames(participant, frame_topic, Deep(setup.frame_rate_hz)),
        mirrors(participant, mirror_topic, Deep()),
        commands(participant, command_topic) {}

  dds::Participant participant;
  dds::Topic<lvt_GroundTruth> truth_topic;
  dds::Topic<lvt_Markers3D> markers_topic;
  dds::Topic<lvt_RigidBodyPose> pose_topic;
  dds::Topic<lvt_CameraFrame> frame_topic;
  dds::Topic<lvt_MirrorState> mirror_topic;
  dds::Topic<lvt_MirrorCommand> command_topic;
  dds::Reader<lvt_GroundTruth> truth;
  dds::Reader<lvt_Markers3D> markers;
  dds::Reader<lvt_RigidBodyPose> poses;
  dds::Reader<lvt_CameraFrame> frames;
  dds::Reader<lvt_MirrorState> mirrors;
  dds::Writer<lvt_MirrorCommand> commands;
};

LiveMonitor::LiveMonitor(const MonitorSetup& setup,
                         const sim::Lab& truth_lab,
                         tracker::TrackerCore& true_tracker,
                         LiveScore& score)
    : setup_(setup),
      truth_lab_(truth_lab),
      true_tracker_(true_tracker),
      score_(score),
      readers_(std::make_unique<Readers>(setup)),
      last_command_(Clock::now() - std::chrono::seconds(1)) {}

LiveMonitor::~LiveMonitor() = default;

void LiveMonitor::Poll() {
  // Once the run is under way the controllers have long had the command.
  if (score_.truths() < 2000) SendTrackCommands();
  TakeTruth();
  TakeCameraFrames();
  TakeMirrorStates();
  const std::int64_t now_ns = runtime::LabClockNs();
  TakeMarkers(now_ns);
  TakePoses();
  for (const tracker::Solution& solution : true_tracker_.Poll(now_ns))
    score_.AddTrue(FromSolution(solution));
  constexpr std::size_t kInstantsKept = 4000;
  if (exposure_.size() > kInstantsKept) exposure_.erase(exposure_.begin());
}

void LiveMonitor::Flush() {
  for (const tracker::Solution& solution : true_tracker_.Flush())
    score_.AddTrue(FromSolution(solution));
}

std::uint64_t LiveMonitor::deadline_missed() const {
  return readers_->frames.counters().deadline_missed.load();
}

// The tracked set as an operator gives it: TRACK with those markers, to every controller.
// Sent again every half second while the services start (a controller acts once per seq).
void LiveMonitor::SendTrackCommands() {
  if (setup_.track_marker_ids.empty() ||
      Clock::now() - last_command_ < std::chrono::milliseconds(500))
    return;
  last_command_ = Clock::now();
  std::vector<std::uint16_t> ids = setup_.track_marker_ids;
  for (int unit : setup_.unit_ids) {
    lvt_MirrorCommand c{};
    c.unit_id = unit;
    c.seq = 1;
    c.t_ns = runtime::LabClockNs();
    c.mode = lvt_MIRROR_TRACK;
    (void)dds::SetString(c.issuer, "lvt demo");
    dds::BorrowSequence(c.track_marker_ids, std::span<std::uint16_t>(ids));
    (void)readers_->commands.Write(c);
  }
}

void LiveMonitor::TakeTruth() {
  for (const auto& s : readers_->truth.Take(kTakeBatch)) {
    if (!s.valid()) continue;
    TruthInstant t = FromGroundTruth(s.data, truth_lab_.spec().subject);
    if (scoring_from_ns_ == 0 || t.t_ns < scoring_from_ns_) continue;
    if (t.t_ns - scoring_from_ns_ > static_cast<std::int64_t>(setup_.duration_s * 1e9))
      scoring_done_ = true;
    score_.AddTruth(std::move(t));
  }
}

void LiveMonitor::TakeCameraFrames() {
  for (const auto& s : readers_->frames.Take(kTakeBatch)) {
    if (!s.valid()) continue;
    ++camera_frames_;
    FrameTimes& times = exposure_[s.data.t_exposure_start_ns];
    times.exposure_end_ns = s.data.t_exposure_end_ns;
    times.last_published_ns = std::max(times.last_published_ns, s.data.t_published_ns);
    ++times.frames;
    if (!truth_lab_.has_unit(s.data.unit_id)) continue;
    true_tracker_.AddFrame(
        cli::TrueCalibrationInput(s.data, truth_lab_.unit(s.data.unit_id).sensor()));
  }
}

void LiveMonitor::TakeMirrorStates() {
  for (const auto& s : readers_->mirrors.Take(kTakeBatch)) {
    if (!s.valid()) continue;
    std::vector<std::pair<std::int64_t, double>> samples;
    tracker::MirrorSamplesFromState(s.data, samples);
    true_tracker_.AddMirrorSamples(s.data.unit_id, samples);
  }
}

void LiveMonitor::TakeMarkers(std::int64_t now_ns) {
  for (const auto& s : readers_->markers.Take(kTakeBatch)) {
    if (!s.valid()) continue;
    // The system has found the subject once every unit's rays are in triangulated points
    // (every mirror pointing at it); scoring starts a second later.
    if (scoring_from_ns_ == 0 && UnitsInSolution(s.data).size() == setup_.unit_ids.size()) {
      scoring_from_ns_ = s.data.t_ns + 1'000'000'000;
    }
    std::int64_t last_pulse = 0;
    for (const auto& m : dds::ViewSequence(s.data.markers)) {
      ++markers_received_;
      if (m.quality == lvt_POINT_OK) last_pulse = std::max(last_pulse, m.t_sample_ns);
    }
    if (last_pulse > 0) AddLatency(last_pulse, s.data.t_published_ns, now_ns);
    score_.AddEstimated(s.data.t_ns, FromMarkers3D(s.data));
  }
}

// The instant is the latest frame start at or before the solution's last OK pulse.
void LiveMonitor::AddLatency(std::int64_t last_pulse_ns,
                             std::int64_t published_ns,
                             std::int64_t now_ns) {
  auto it = exposure_.upper_bound(last_pulse_ns);
  if (it == exposure_.begin()) return;
  const FrameTimes& times = std::prev(it)->second;
  if (times.exposure_end_ns < last_pulse_ns || published_ns <= 0) return;
  latency_.total.push_back((published_ns - times.exposure_end_ns) * 1e-3);
  // The split needs the latest unit's frame, which may reach the demo after the solution:
  // only instants whose every frame is here.
  if (times.frames >= setup_.unit_ids.size()) {
    latency_.to_camera_frame.push_back((times.last_published_ns - times.exposure_end_ns) * 1e-3);
    latency_.to_markers3d.push_back((published_ns - times.last_published_ns) * 1e-3);
  }
  latency_.to_demo.push_back((now_ns - published_ns) * 1e-3);
}

void LiveMonitor::TakePoses() {
  for (const auto& s : readers_->poses.Take(kTakeBatch)) {
    if (!s.valid()) continue;
    if (!s.data.valid) {
      score_.AddWithheldBody(std::string(dds::GetString(s.data.body_name)));
      continue;
    }
    score_.AddEstimatedBody(s.data.t_ns,
                            std::string(dds::GetString(s.data.body_name)),
                            tracker::GlobalFromBody(s.data));
  }
}

}  // namespace lvt::demo
