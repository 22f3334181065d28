// Input staleness of a periodic stream, with the semantics of a DDS DEADLINE as Cyclone
// reports it (STACK-NOTES): after the last frame, the first miss when `deadline_ns` passed
// without a new one, then one more miss per `period_ns` while the stream stays silent.
// Counting starts with the first frame (a camera that never started is not "late").
//
// The gateway measures this itself instead of requesting a DEADLINE on its CameraRaw reader:
// a requested deadline stricter than the writer offers makes the pair incompatible (never
// connected), and the deadline must work for every driver, DDS or not.
#pragma once

#include <cstdint>

namespace lvt::camera_gateway {

class StalenessMonitor {
 public:
  // deadline_ns, period_ns > 0 (the gateway uses 1.5 frame periods and one frame period).
  StalenessMonitor(std::int64_t deadline_ns, std::int64_t period_ns)
      : deadline_ns_(deadline_ns), period_ns_(period_ns) {}

  // A frame arrived at `now_ns` (any monotonic clock).
  void OnFrame(std::int64_t now_ns) {
    started_ = true;
    stale_ = false;
    next_miss_ns_ = now_ns + deadline_ns_;
  }

  // Misses that became due up to `now_ns` since the previous call.
  std::uint64_t Poll(std::int64_t now_ns) {
    if (!started_) return 0;
    std::uint64_t misses = 0;
    while (now_ns >= next_miss_ns_) {
      ++misses;
      next_miss_ns_ += period_ns_;
    }
    total_ += misses;
    if (misses > 0) stale_ = true;
    return misses;
  }

  // True from the first miss until the next frame.
  bool stale() const { return stale_; }
  std::uint64_t total() const { return total_; }

 private:
  std::int64_t deadline_ns_;
  std::int64_t period_ns_;
  bool started_ = false;
  bool stale_ = false;
  std::int64_t next_miss_ns_ = 0;
  std::uint64_t total_ = 0;
};

}  // namespace lvt::camera_gateway
