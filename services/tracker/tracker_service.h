// lvt-tracker on DDS (docs/tracker.md): reads CameraFrame, MirrorState and UnitCalibration,
// runs TrackerCore, publishes Markers3D and RigidBodyPose. One process for the lab (not per
// unit). Units come and go at run time: each unit is one instance of the keyed topics, seen
// stale when its frames stop (DEADLINE event, or no frame for stale_after_periods of its own
// frame period, or its writer gone) and live again with its next frame.
#pragma once

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "config/lab_config.h"
#include "dds/entities.h"
#include "dds/topics.h"
#include "runtime/service.h"
#include "tracker_core.h"
#include "tracker_options.h"
#include "tracker_wire.h"
#include "wire/calibration_feed.h"

namespace lvt::tracker {

class TrackerService {
 public:
  TrackerService(runtime::ServiceContext& ctx, TrackerServiceOptions options);
  ~TrackerService();
  TrackerService(const TrackerService&) = delete;
  TrackerService& operator=(const TrackerService&) = delete;

  // Offers every [[unit]]'s calibration files to the calibration feed as version 1. Returns
  // the number of units calibrated; problems are logged and counted (the unit waits for a
  // UnitCalibration).
  int LoadCalibrationFiles();
  // One pass: waits up to `timeout` for data, takes everything, solves and publishes.
  void Step(std::chrono::nanoseconds timeout);
  void WakeUp();

  const TrackerCore& core() const { return core_; }
  std::uint64_t published() const { return published_; }

 private:
  struct UnitLink {
    int id = 0;
    const config::UnitConfig* config = nullptr;  // null: a unit known only by its calibration
    std::int64_t period_ns = 0;
    std::int64_t last_frame_rx_ns = 0;  // lab clock when its newest frame was taken
    bool has_frames = false;
    bool stale = false;
    // A stale spell is logged only once it outlasts kLoggedStaleSpellNs: on a busy machine a
    // frame later than the 1.5-period deadline makes spells of one period many times a
    // second, which would bury the log. Brief ones are counted in the status line instead.
    std::int64_t stale_since_ns = 0;
    std::string stale_why;
    bool stale_logged = false;
    int brief_stale_spells = 0;  // since the last status line
    prometheus::Gauge* stale_gauge = nullptr;
    prometheus::Gauge* version_gauge = nullptr;
    prometheus::Gauge* created_gauge = nullptr;
    prometheus::Counter* stale_events = nullptr;
  };
  // The constructor's stages, in this order: the metrics (docs/tracker.md "Metrics"), one
  // UnitLink per [[unit]] with its per-unit metrics, then the readers, writers and wait set.
  void RegisterMetrics(prometheus::Registry& registry);
  void AddUnitLinks(prometheus::Registry& registry);
  UnitLink& AddUnitLink(int id, double frame_rate_hz, const config::UnitConfig* config);
  void OpenEntities();
  void TakeCalibrations();
  bool UseCalibration(const wire::UnitCalibrationData& data);
  void CountRefusal(wire::CalibrationRefusal reason);
  void TakeMirrorStates();
  void TakeFrames(std::int64_t now_ns);
  void CheckStale(std::int64_t now_ns);
  void SetStale(UnitLink& unit, bool stale, const char* why, std::int64_t now_ns);
  void Publish(const std::vector<Solution>& solutions);
  void ExportCounters();
  void CountBad(const std::string& reason);  // counted only (the caller logged)
  void CountUnknownUnit(const char* topic, int unit_id, std::int64_t now_ns);
  void CountBad(const std::string& reason, const std::string& detail);

  runtime::ServiceContext& ctx_;
  TrackerServiceOptions options_;
  TrackerCore core_;
  std::map<int, UnitLink> units_;

  dds::Topic<lvt_CameraFrame> frame_topic_;
  dds::Topic<lvt_MirrorState> mirror_topic_;
  dds::Topic<lvt_UnitCalibration> calibration_topic_;
  dds::Topic<lvt_Markers3D> markers_topic_;
  dds::Topic<lvt_RigidBodyPose> pose_topic_;
  wire::CalibrationFeed calibrations_;
  // Filled by frame_reader_'s listener thread, so declared before the reader: members die in
  // reverse order, and the reader (whose deletion waits for a running listener) must go first.
  std::mutex deadline_mutex_;
  std::vector<dds_instance_handle_t> deadline_instances_;  // from the listener thread
  std::unique_ptr<dds::Reader<lvt_CameraFrame>> frame_reader_;
  std::unique_ptr<dds::Reader<lvt_MirrorState>> mirror_reader_;
  std::unique_ptr<dds::Reader<lvt_UnitCalibration>> calibration_reader_;
  std::unique_ptr<dds::Writer<lvt_Markers3D>> markers_writer_;
  std::unique_ptr<dds::Writer<lvt_RigidBodyPose>> pose_writer_;
  std::unique_ptr<dds::WaitSet> waitset_;

  // Metrics (docs/tracker.md "Metrics").
  prometheus::Histogram* latency_ = nullptr;
  prometheus::Histogram* skew_ = nullptr;
  prometheus::Gauge* markers_tracked_ = nullptr;
  prometheus::Counter* markers_total_ = nullptr;
  prometheus::Counter* rays_rejected_ = nullptr;
  prometheus::Counter* markers_rejected_by_body_ = nullptr;
  prometheus::Counter* reflection_corrected_ = nullptr;
  prometheus::Counter* reflection_uncorrected_ = nullptr;
  prometheus::Counter* reflection_contradicted_ = nullptr;
  prometheus::Counter* instants_complete_ = nullptr;
  prometheus::Counter* instants_forced_ = nullptr;
  prometheus::Counter* rays_extrapolated_ = nullptr;
  prometheus::Counter* bodies_from_points_ = nullptr;
  prometheus::Counter* bodies_from_rays_ = nullptr;
  prometheus::Counter* bodies_invalid_ = nullptr;
  prometheus::Counter* write_errors_ = nullptr;
  prometheus::Family<prometheus::Counter>* bad_input_family_ = nullptr;
  prometheus::Family<prometheus::Gauge>* unit_stale_family_ = nullptr;
  prometheus::Family<prometheus::Gauge>* unit_version_family_ = nullptr;
  prometheus::Family<prometheus::Gauge>* unit_created_family_ = nullptr;
  prometheus::Family<prometheus::Counter>* unit_stale_events_family_ = nullptr;
  std::map<std::string, prometheus::Counter*> bad_input_;
  std::map<std::pair<std::string, int>, std::int64_t> unknown_unit_logged_ns_;  // CountUnknownUnit
  std::map<std::string, std::uint64_t> exported_;  // core counters already exported

  SolutionSamples samples_;  // reused for every solution published
  std::uint64_t published_ = 0;
  std::int64_t next_summary_ns_ = 0;
  std::vector<double> recent_latency_us_;
};

}  // namespace lvt::tracker
