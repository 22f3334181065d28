// camera-gateway@U on DDS (docs/camera-gateway.md): frames from a CameraDriver, checked and
// corrected with the unit's internal calibration (frame_correction.h), published as
// CameraFrame under a DEADLINE from the unit's frame rate; the calibration is replaced at
// run time by newer UnitCalibration versions for the unit. main.cpp only builds this from
// the lab config and calls Step() until shutdown.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "camera_driver.h"
#include "config/lab_config.h"
#include "dds/entities.h"
#include "dds/topics.h"
#include "frame_correction.h"
#include "gateway_options.h"
#include "raw_frame.h"
#include "staleness.h"
#include "wire/calibration_feed.h"

namespace prometheus {
class Registry;
}  // namespace prometheus

namespace spdlog {
class logger;
}

namespace lvt::camera_gateway {

// What the runtime gives the gateway (ServiceContext in the process, plain objects in tests).
struct GatewayEnvironment {
  prometheus::Registry* metrics = nullptr;  // required
  spdlog::logger* log = nullptr;            // required
  // EventOptions for a reader/writer on a topic (ServiceContext::DdsEvents); may be empty.
  std::function<dds::EventOptions(const std::string& topic)> dds_events;
  // Called when the gateway's health changes: degraded = uncorrected or input stale.
  std::function<void(bool degraded, const std::string& message)> on_state;
  // Every [[unit]] id of the lab config: the other units' calibrations on the shared topic are
  // passed over, a calibration for a unit not among them is refused (wire::CalibrationFeed).
  std::vector<int> lab_unit_ids;
};

// What became of the [[unit]] internal_calibration file at start (Gateway::LoadCalibrationFile).
struct StartCalibration {
  bool from_file = false;
  std::string note;   // why uncorrected, for the log
  std::string error;  // non-empty: refuse to start
};

struct GatewayCounters {
  std::uint64_t frames_published = 0;
  std::uint64_t frames_rejected = 0;
  std::uint64_t markers = 0;
  std::uint64_t publish_errors = 0;
  std::uint64_t calibrations_applied = 0;
  std::uint64_t calibrations_refused = 0;
  std::uint64_t calibrations_ignored = 0;  // not newer than the one in use
  std::uint64_t input_deadline_misses = 0;
};

class Gateway {
 public:
  // Starts uncorrected, with the nominal intrinsics of `config`.
  Gateway(const dds::Participant& participant,
          const config::UnitConfig& unit,
          GatewayConfig config,
          std::unique_ptr<CameraDriver> driver,
          GatewayEnvironment environment);
  ~Gateway();
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  // The unit's internal_calibration file through the calibration feed (version 1) if the key
  // is set and the file exists; otherwise the gateway stays uncorrected and `note` says why. A
  // file that exists but is refused (unreadable, another unit's) is an error naming the file
  // and key: the gateway refuses to start rather than run silently uncorrected.
  StartCalibration LoadCalibrationFile(const config::UnitConfig& unit);

  // One turn of the loop: new calibrations, then the frames the driver delivers within
  // `timeout`, then the staleness check. Never throws for bad input.
  void Step(std::chrono::nanoseconds timeout);

  bool driver_finished() const { return driver_->finished(); }
  const UnitCorrection& correction() const { return correction_; }
  const GatewayCounters& counters() const { return counters_; }
  const CameraDriver& driver() const { return *driver_; }
  // Blocks until the CameraFrame readers acknowledged everything written (end of a replay).
  void Flush(std::chrono::nanoseconds timeout) const;
  // Blocks until a CameraFrame reader matched or the timeout passed; true if one did.
  bool WaitForReader(std::chrono::nanoseconds timeout) const;

 private:
  struct Metrics;
  void TakeCalibrations();
  void UseCalibration(const wire::UnitCalibrationData& data, const std::string& source);
  void HandleFrame(RawFrame& frame);
  void Publish(const CorrectedFrame& frame);
  void UpdateState();
  void LogLimited(const std::string& kind, const std::string& text);

  int unit_id_;
  GatewayConfig config_;
  UnitCorrection correction_;
  std::unique_ptr<CameraDriver> driver_;
  GatewayEnvironment env_;
  std::unique_ptr<Metrics> metrics_;
  InputChecker checker_;
  StalenessMonitor staleness_;
  wire::CalibrationFeed calibrations_;

  dds::Topic<lvt_CameraFrame> frame_topic_;
  dds::Writer<lvt_CameraFrame> frame_writer_;
  dds::Topic<lvt_UnitCalibration> calibration_topic_;
  dds::Reader<lvt_UnitCalibration> calibration_reader_;

  std::vector<RawFrame> frames_;
  CorrectedFrame corrected_;
  std::vector<lvt_CameraMarker> wire_markers_;
  GatewayCounters counters_;
  std::uint64_t driver_bad_input_seen_ = 0;
  std::uint64_t driver_misses_seen_ = 0;
  std::uint64_t missing_seen_ = 0;
  bool reported_degraded_ = false;
  bool reported_once_ = false;
  std::string reported_message_;
  // Rate limit of repeated warnings: per kind, the count and the time of the last line.
  struct LogState {
    std::uint64_t logged = 0;
    std::uint64_t suppressed = 0;
    std::chrono::steady_clock::time_point last{};
  };
  std::vector<std::pair<std::string, LogState>> log_states_;
};

}  // namespace lvt::camera_gateway
