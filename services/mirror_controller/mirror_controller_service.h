// lvt-mirror-controller@U on DDS (issue 6, docs/mirror-controller.md): reads EncoderSample,
// CameraFrame and MirrorCommand of unit U and the tracker's Markers3D, runs the
// MirrorController core once per encoder batch, writes ServoCommand and publishes MirrorState
// at the encoder rate (every encoder sample since the previous state in MirrorState.samples).
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/lab_config.h"
#include "controller.h"
#include "dds/entities.h"
#include "dds/topics.h"
#include "dds/unit_topic.h"
#include "mirror_controller_options.h"
#include "runtime/service.h"
#include "state_cadence.h"
#include "wire/calibration_feed.h"

namespace lvt::mirror_controller {

class MirrorControllerService {
 public:
  MirrorControllerService(runtime::ServiceContext& ctx, ServiceConfig config);
  ~MirrorControllerService();

  // The unit's lvt_calibration file through the calibration feed (version 1), for the 3D
  // feed-forward. A missing, unreadable or other unit's file is not fatal (the controller
  // points from its frames without feed-forward): the returned note says what happened.
  std::string LoadCalibrationFile(const config::UnitConfig& unit);

  // Takes every pending input, runs the controller, writes the outputs. Never throws for bad
  // input (counted in metrics, logged at most once per burst).
  void Step();
  // Blocks until an encoder sample is pending or the timeout passes.
  void WaitForInput(std::chrono::nanoseconds timeout);

  const MirrorController& controller() const { return controller_; }

 private:
  struct Metrics;
  void TakeCommands();
  void TakeFrames();
  void TakeMarkers3D();
  void TakeCalibrations();
  void PublishState(const std::vector<lvt_MirrorAngleSample>& samples);
  void WriteServo(const ServoOutput& out);
  void SyncMetrics();
  void WarnBadInput(const std::string& what);
  void Trace(std::size_t encoder_samples);

  runtime::ServiceContext& ctx_;
  ServiceConfig config_;
  MirrorController controller_;
  // This unit's only: every unit's encoder runs at 1 kHz (dds/unit_topic.h).
  dds::UnitTopic<lvt_EncoderSample> encoder_topic_;
  dds::UnitTopic<lvt_CameraFrame> frame_topic_;
  dds::Topic<lvt_Markers3D> markers_topic_;
  dds::Topic<lvt_MirrorCommand> command_topic_;
  dds::Topic<lvt_MirrorState> state_topic_;
  dds::Topic<lvt_ServoCommand> servo_topic_;
  dds::Reader<lvt_EncoderSample> encoder_reader_;
  dds::Reader<lvt_CameraFrame> frame_reader_;
  dds::Reader<lvt_Markers3D> markers_reader_;
  dds::Reader<lvt_MirrorCommand> command_reader_;
  dds::Writer<lvt_MirrorState> state_writer_;
  dds::Writer<lvt_ServoCommand> servo_writer_;
  dds::Topic<lvt_UnitCalibration> calibration_topic_;
  dds::Reader<lvt_UnitCalibration> calibration_reader_;
  std::unique_ptr<Metrics> metrics_;
  wire::CalibrationFeed calibrations_;
  // Encoder samples not yet in a MirrorState; written once per frame (state_cadence.h).
  StateCadence cadence_;
  std::vector<lvt_MirrorAngleSample> pending_samples_;
  std::uint64_t state_seq_ = 0;
  std::uint64_t servo_seq_ = 0;
  std::chrono::steady_clock::time_point last_encoder_wall_;
  bool encoder_lost_ = false;
  std::chrono::steady_clock::time_point last_metrics_sync_;
  std::chrono::steady_clock::time_point last_warning_;
  Mode last_logged_mode_ = Mode::kTrack;
  FaultReason last_logged_fault_ = FaultReason::kNone;
  std::uint64_t suppressed_warnings_ = 0;
  // Debug trace (LVT_MIRROR_TRACE_DIR): one CSV line per control step.
  std::FILE* trace_ = nullptr;
};

}  // namespace lvt::mirror_controller
