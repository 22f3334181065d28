#include "replay_driver.h"

#include <algorithm>
#include <thread>

namespace lvt::camera_gateway {

ReplayDriver::ReplayDriver(const std::filesystem::path& path, ReplayOptions options)
    : path_(path), options_(options), reader_(path) {
  if (!reader_.open_status().ok) {
    end_ = true;
    Report(reader_.open_status().ToString());
  }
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
    out.push_back(std::to_string(messages_dropped_) + " more bad lines in " + path_.string() +
                  " not listed");
    messages_dropped_ = 0;
  }
  return out;
}

std::string ReplayDriver::Describe() const {
  return "replay " + path_.string() +
         (options_.realtime ? " (original timing)" : " (as fast as possible)");
}

bool ReplayDriver::Fill() {
  while (!pending_ && !end_) {
    io::RawFrame frame;
    io::IoStatus error;
    switch (reader_.Next(frame, error)) {
      case io::RawFrameLogReader::Result::kEnd:
        end_ = true;
        break;
      case io::RawFrameLogReader::Result::kBadLine:
        ++bad_lines_;
        Report(error.ToString());
        break;
      case io::RawFrameLogReader::Result::kFrame: {
        const auto& units = options_.lab_unit_ids;
        if (!units.empty() && std::find(units.begin(), units.end(), frame.unit_id) == units.end()) {
          ++bad_lines_;
          Report(path_.string() + ":" + std::to_string(frame.source_line) + ": unit_id " +
                 std::to_string(frame.unit_id) + " is not a [[unit]] of the lab config");
          break;
        }
        if (frame.unit_id != options_.unit_id) {
          ++other_units_;
          break;
        }
        frame.source_id = 0;  // one file, one source
        pending_ = std::move(frame);
        break;
      }
    }
  }
  return pending_.has_value();
}

std::size_t ReplayDriver::Poll(std::chrono::nanoseconds timeout,
                               std::vector<io::RawFrame>& frames) {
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
