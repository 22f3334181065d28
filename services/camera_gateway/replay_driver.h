// ReplayDriver: a camera's raw frames from a recording (MCAP, docs/recording.md: its CameraRaw
// channel), at the original timing or as fast as possible. Frames keep their recorded
// timestamps (a replay is the recording, not a new measurement); frames of the lab's other
// units are skipped; a message that does not decode, or a frame of a unit the lab does not
// have, is counted, reported with its file and message index (TakeBadInputMessages) and
// skipped, so one bad message loses one frame.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "camera_driver.h"
#include "io/calibration_data.h"  // IoStatus
#include "raw_frame.h"

namespace lvt::camera_gateway {

struct ReplayOptions {
  int unit_id = 0;
  // true: frame k is handed over (t_end_k - t_end_0) after the first, by the steady clock,
  // as it was recorded (a frame exists once its exposure ended). false: as fast as the
  // gateway takes them, up to max_batch per Poll.
  bool realtime = true;
  std::size_t max_batch = 64;
  // The lab config's unit ids: a frame of a unit outside them is bad input, not another
  // unit's frame. Empty: every unit is taken to exist.
  std::vector<int> lab_unit_ids = {};
};

class ReplayDriver : public CameraDriver {
 public:
  ReplayDriver(const std::filesystem::path& path, ReplayOptions options);

  // Open/header status of the file; a driver whose open failed is finished() at once.
  const io::IoStatus& open_status() const { return open_status_; }

  std::size_t Poll(std::chrono::nanoseconds timeout, std::vector<RawFrame>& frames) override;
  bool finished() const override { return end_ && !pending_; }
  std::uint64_t bad_input() const override { return bad_messages_; }
  std::vector<std::string> TakeBadInputMessages() override;
  std::string Describe() const override;
  // "file: CameraRaw message N".
  std::string Origin(const RawFrame& frame) const override;

  std::uint64_t frames_other_units() const { return other_units_; }
  std::uint64_t frames_delivered() const { return delivered_; }

 private:
  // Reads ahead to the next frame of this unit (into pending_); false at the end.
  bool Fill();
  // A recording's CameraRaw frames, read at open (frames of other units are not kept; the
  // MCAP reader holds the file in memory anyway).
  void LoadRecording();
  bool UsableUnit(const RawFrame& frame);

  std::filesystem::path path_;
  ReplayOptions options_;
  io::IoStatus open_status_;
  std::deque<RawFrame> recorded_;
  std::optional<RawFrame> pending_;
  bool end_ = false;
  bool anchored_ = false;
  std::chrono::steady_clock::time_point anchor_wall_;
  std::int64_t anchor_t_ns_ = 0;
  std::uint64_t bad_messages_ = 0;
  std::uint64_t other_units_ = 0;
  std::uint64_t delivered_ = 0;
  // Messages not yet taken, at most kMaxQueuedMessages; the rest are only counted.
  static constexpr std::size_t kMaxQueuedMessages = 1000;
  std::vector<std::string> messages_;
  std::uint64_t messages_dropped_ = 0;
  void Report(std::string message);
};

}  // namespace lvt::camera_gateway
