// ReplayDriver: raw frames from a raw-frame log (io/raw_frame_log.h), at the original timing
// or as fast as possible. Frames keep their recorded timestamps (a replay is the recording,
// not a new measurement); frames of other units in the log are skipped; a malformed line
// is counted, kept in last_error() and skipped, so one bad line loses one frame.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "camera_driver.h"
#include "io/raw_frame_log.h"

namespace lvt::camera_gateway {

struct ReplayOptions {
  int unit_id = 0;
  // true: frame k is handed over (t_end_k - t_end_0) after the first, by the steady clock,
  // as it was recorded (a frame exists once its exposure ended). false: as fast as the
  // gateway takes them, up to max_batch per Poll.
  bool realtime = true;
  std::size_t max_batch = 64;
};

class ReplayDriver : public CameraDriver {
 public:
  ReplayDriver(const std::filesystem::path& path, ReplayOptions options);

  // Open/header status of the file; a driver whose open failed is finished() at once.
  const io::IoStatus& open_status() const { return reader_.open_status(); }

  std::size_t Poll(std::chrono::nanoseconds timeout, std::vector<io::RawFrame>& frames) override;
  bool finished() const override { return end_ && !pending_; }
  std::uint64_t bad_input() const override { return bad_lines_; }
  std::string last_error() const override { return last_error_; }
  std::string Describe() const override;

  std::uint64_t frames_other_units() const { return other_units_; }
  std::uint64_t frames_delivered() const { return delivered_; }

 private:
  // Reads ahead to the next frame of this unit (into pending_); false at the end.
  bool Fill();

  std::filesystem::path path_;
  ReplayOptions options_;
  io::RawFrameLogReader reader_;
  std::optional<io::RawFrame> pending_;
  bool end_ = false;
  bool anchored_ = false;
  std::chrono::steady_clock::time_point anchor_wall_;
  std::int64_t anchor_t_ns_ = 0;
  std::uint64_t bad_lines_ = 0;
  std::uint64_t other_units_ = 0;
  std::uint64_t delivered_ = 0;
  std::string last_error_;
};

}  // namespace lvt::camera_gateway
