#include "state_cadence.h"

#include <algorithm>
#include <cmath>

namespace lvt::mirror_controller {

StateCadence::StateCadence(double frame_rate_hz, std::size_t max_samples)
    : period_ns_(std::max<std::int64_t>(1, std::llround(1e9 / frame_rate_hz))),
      max_samples_(std::max<std::size_t>(1, max_samples)) {}

void StateCadence::OnFrame(std::int64_t t_exposure_end_ns) {
  if (anchored_ && t_exposure_end_ns <= anchor_end_ns_) return;  // old or repeated frame
  const bool first = !anchored_;
  anchored_ = true;
  anchor_end_ns_ = t_exposure_end_ns;
  // The frame arrives after its exposure ended, so its state has normally gone out already;
  // the end waited for is the next one (an earlier pending end the anchor corrects stands).
  if (first) next_end_ns_ = NextEndAfter(t_exposure_end_ns);
}

std::int64_t StateCadence::NextEndAfter(std::int64_t t) const {
  if (t < anchor_end_ns_) {
    const std::int64_t back = (anchor_end_ns_ - t - 1) / period_ns_;  // whole periods before
    return anchor_end_ns_ - back * period_ns_;
  }
  return anchor_end_ns_ + ((t - anchor_end_ns_) / period_ns_ + 1) * period_ns_;
}

bool StateCadence::Due(std::size_t pending, std::int64_t newest_ns) {
  if (pending == 0) return false;
  const bool due = !written_ || pending >= max_samples_ ||
                   (anchored_ && newest_ns >= next_end_ns_) ||
                   newest_ns - last_written_ns_ >= period_ns_;  // no frames: once per period
  if (!due) return false;
  written_ = true;
  last_written_ns_ = newest_ns;
  if (anchored_) next_end_ns_ = NextEndAfter(newest_ns);
  return true;
}

}  // namespace lvt::mirror_controller
