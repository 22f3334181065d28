#include "replay_driver.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <thread>

#include "camera_raw_sample.h"
#include "dds/cdr.h"
#include "dds/topics.h"
#include "mcap/format.h"
#include "recording/recording_file.h"

namespace lvt::camera_gateway {

namespace {

bool StartsWithMcapMagic(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char head[8] = {};
  in.read(head, sizeof head);
  return in.gcount() == 8 &&
         std::equal(
             std::begin(head), std::end(head), mcap::kMagic.begin(), [](char a, std::uint8_t b) {
               return static_cast<std::uint8_t>(a) == b;
             });
}

}  // namespace

ReplayDriver::ReplayDriver(const std::filesystem::path& path, ReplayOptions options)
    : path_(path), options_(options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    open_status_ = io::IoStatus::Error(path.string(), 0, 0, "no such file");
  } else if (!StartsWithMcapMagic(path)) {
    // Earlier versions replayed a JSON-lines "raw-frame log"; recordings replaced it.
    open_status_ = io::IoStatus::Error(
        path.string(),
        0,
        0,
        "not an MCAP recording (the replay driver reads a recording's CameraRaw channel: record "
        "the lab with [services.recorder] or `lvt demo`, docs/recording.md)");
  } else {
    LoadRecording();
  }
  if (!open_status_.ok) {
    end_ = true;
    Report(open_status_.ToString());
  }
}

void ReplayDriver::LoadRecording() {
  std::string error;
  const auto file = recording::RecordingFile::Open(path_, &error);
  const recording::RecordedTopic* raw = file ? file->FindTopic("CameraRaw") : nullptr;
  if (file == nullptr) {
    open_status_ = io::IoStatus::Error(path_.string(), 0, 0, error);
    return;
  }
  if (raw == nullptr || !raw->usable()) {
    open_status_ = io::IoStatus::Error(
        path_.string(),
        0,
        0,
        raw == nullptr ? "no CameraRaw channel: the camera gateway replays a camera's raw frames "
                         "(record with topics = all, or include CameraRaw)"
                       : "CameraRaw: " + raw->unusable_because);
    return;
  }
  dds::DecodedSample<lvt_CameraRaw> sample;
  int index = 0;
  mcap::IterationReport report;
  (void)file->ForEach(
      {"CameraRaw"},
      [&](const recording::RecordedTopic&, const mcap::MessageView& m) {
        ++index;
        if (!sample.Decode(m.data).ok()) {
          ++bad_messages_;
          Report(path_.string() + ": CameraRaw message " + std::to_string(index) +
                 ": does not decode (damaged or not a CameraRaw sample)");
          return true;
        }
        RawFrame frame = FromCameraRaw(sample.get(), 0);
        frame.recording_index = index;
        if (UsableUnit(frame)) recorded_.push_back(std::move(frame));
        return true;
      },
      &report);
  if (report.chunks_skipped > 0) {
    bad_messages_ += report.chunks_skipped;
    Report(path_.string() + ": " + std::to_string(report.chunks_skipped) +
           " damaged chunk(s) left out" +
           (report.problems.empty() ? std::string() : " (" + report.problems.front().what + ")"));
  }
}

std::string ReplayDriver::Origin(const RawFrame& frame) const {
  return path_.string() + ": CameraRaw message " + std::to_string(frame.recording_index);
}

void ReplayDriver::Report(std::string message) {
  if (messages_.size() < kMaxQueuedMessages) {
    messages_.push_back(std::move(message));
  } else {
    ++messages_dropped_;
  }
}

std::vector<std::string> ReplayDriver::TakeBadInputMessages() {
  std::vector<std::string> out;
  out.swap(messages_);
  if (messages_dropped_ > 0) {
    out.push_back(std::to_string(messages_dropped_) + " more bad messages in " + path_.string() +
                  " not listed");
    messages_dropped_ = 0;
  }
  return out;
}

std::string ReplayDriver::Describe() const {
  return "replay " + path_.string() +
         (options_.realtime ? " (original timing)" : " (as fast as possible)");
}

// A frame of a unit the lab does not have is bad input; one of another [[unit]] is passed
// over (counted); true for this driver's unit.
bool ReplayDriver::UsableUnit(const RawFrame& frame) {
  const auto& units = options_.lab_unit_ids;
  if (!units.empty() && std::find(units.begin(), units.end(), frame.unit_id) == units.end()) {
    ++bad_messages_;
    Report(Origin(frame) + ": unit_id " + std::to_string(frame.unit_id) +
           " is not a [[unit]] of the lab config");
    return false;
  }
  if (frame.unit_id != options_.unit_id) {
    ++other_units_;
    return false;
  }
  return true;
}

bool ReplayDriver::Fill() {
  while (!pending_ && !end_) {
    if (recorded_.empty()) {
      end_ = true;
      break;
    }
    pending_ = std::move(recorded_.front());
    recorded_.pop_front();
    pending_->source_id = 0;  // one file, one source
  }
  return pending_.has_value();
}

std::size_t ReplayDriver::Poll(std::chrono::nanoseconds timeout, std::vector<RawFrame>& frames) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::size_t added = 0;
  while (added < options_.max_batch && Fill()) {
    if (options_.realtime) {
      const std::int64_t t = pending_->t_exposure_end_ns;
      if (!anchored_) {
        anchored_ = true;
        anchor_wall_ = std::chrono::steady_clock::now();
        anchor_t_ns_ = t;
      }
      // A recording whose times go backwards is released at once (the gateway then refuses
      // or accepts it on its own merits); forward gaps are waited out.
      const auto due =
          anchor_wall_ + std::chrono::nanoseconds(std::max<std::int64_t>(0, t - anchor_t_ns_));
      if (due > std::chrono::steady_clock::now()) {
        if (added > 0 || due > deadline) {
          if (added == 0) std::this_thread::sleep_until(deadline);
          break;
        }
        std::this_thread::sleep_until(due);
      }
    }
    frames.push_back(std::move(*pending_));
    pending_.reset();
    ++added;
    ++delivered_;
  }
  if (added == 0 && finished())
    std::this_thread::sleep_until(
        std::min(deadline, std::chrono::steady_clock::now() + std::chrono::milliseconds(1)));
  return added;
}

}  // namespace lvt::camera_gateway
