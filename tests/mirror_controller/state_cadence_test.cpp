// StateCadence: MirrorState once per camera frame, at the first encoder sample that closes
// the exposure, never holding back a sample an instant needs.
#include "state_cadence.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace lvt::mirror_controller {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// Feeds 1 kHz samples at whole milliseconds [from, to) and frames whose exposures end at
// `first_end + k * 5 ms` (announced `frame_delay` after the end, as a gateway delivers them);
// returns the sample times at which a state was written.
std::vector<std::int64_t> FeedSamples(StateCadence& cadence,
                                      std::int64_t from,
                                      std::int64_t to,
                                      bool frames,
                                      std::int64_t first_end = 3'700'000,
                                      std::int64_t frame_delay = 600'000) {
  std::vector<std::int64_t> written;
  std::size_t pending = 0;
  std::int64_t next_frame_end = first_end;
  for (std::int64_t t = from; t < to; t += kMs) {
    while (frames && next_frame_end + frame_delay <= t) {
      cadence.OnFrame(next_frame_end);
      next_frame_end += 5 * kMs;
    }
    ++pending;
    if (cadence.Due(pending, t)) {
      written.push_back(t);
      pending = 0;
    }
  }
  return written;
}

TEST(StateCadence, WithoutFramesOnePerFramePeriod) {
  StateCadence cadence(200.0, 64);
  const std::vector<std::int64_t> w = FeedSamples(cadence, 0, 31 * kMs, false);
  // The first sample at once, then every fifth.
  EXPECT_EQ(
      w, (std::vector<std::int64_t>{0, 5 * kMs, 10 * kMs, 15 * kMs, 20 * kMs, 25 * kMs, 30 * kMs}));
}

TEST(StateCadence, FollowsTheExposureEndsOfTheUnitsFrames) {
  StateCadence cadence(200.0, 64);
  const std::vector<std::int64_t> w = FeedSamples(cadence, 0, 60 * kMs, true);
  // Exposures end at 3.7, 8.7, 13.7 ... ms: after the first frame is known, every state is
  // written at the first sample past an end (4, 9, 14 ... ms) and at no other time.
  std::vector<std::int64_t> after_anchor;
  for (std::int64_t t : w)
    if (t > 5 * kMs) after_anchor.push_back(t);
  ASSERT_FALSE(after_anchor.empty());
  for (std::int64_t t : after_anchor) EXPECT_EQ((t / kMs) % 5, 4) << t;
  for (std::int64_t end = 8'700'000; end < 59 * kMs; end += 5 * kMs) {
    // The sample closing each exposure is written in the state made at it.
    const std::int64_t closing = (end / kMs + 1) * kMs;
    EXPECT_NE(std::find(w.begin(), w.end(), closing), w.end()) << "exposure end " << end;
  }
  // One state per frame period.
  EXPECT_NEAR(static_cast<double>(after_anchor.size()), (60.0 - 9.0) / 5.0, 1.0);
}

TEST(StateCadence, KeepsGoingWhenFramesStop) {
  StateCadence cadence(200.0, 64);
  FeedSamples(cadence, 0, 20 * kMs, true);
  const std::vector<std::int64_t> w = FeedSamples(cadence, 20 * kMs, 60 * kMs, false);
  ASSERT_GE(w.size(), 7u);
  for (std::size_t i = 1; i < w.size(); ++i) EXPECT_EQ(w[i] - w[i - 1], 5 * kMs);
}

TEST(StateCadence, NeverMoreSamplesThanTheBound) {
  StateCadence cadence(10.0, 16);  // 100 ms frames, 16 samples at most
  const std::vector<std::int64_t> w = FeedSamples(cadence, 0, 100 * kMs, false);
  for (std::size_t i = 1; i < w.size(); ++i) EXPECT_LE(w[i] - w[i - 1], 16 * kMs);
  EXPECT_GE(w.size(), 6u);
}

TEST(StateCadence, AnOldFrameDoesNotMoveThePrediction) {
  StateCadence cadence(200.0, 64);
  cadence.OnFrame(3'700'000);
  cadence.OnFrame(1'000'000);            // a stale frame
  EXPECT_TRUE(cadence.Due(1, 4 * kMs));  // first batch
  EXPECT_FALSE(cadence.Due(1, 5 * kMs));
  EXPECT_FALSE(cadence.Due(2, 8 * kMs));
  EXPECT_TRUE(cadence.Due(3, 9 * kMs));  // past 8.7 ms
}

}  // namespace
}  // namespace lvt::mirror_controller
