// When the mirror controller writes MirrorState: once per camera frame, right after the
// encoder sample that closes the frame's exposure (docs/topics.md "What MirrorState
// promises").
//
// Every reader uses MirrorState at frame rate: the tracker solves an instant when each unit's
// frame and the encoder samples up to that frame's last LED pulse are in; the recorder keeps
// the samples, which a state carries in full (`samples`). Written per encoder sample (1 kHz)
// the topic cost the tracker and the recorder a wake-up and a delivery per millisecond per
// unit, five times what they use. Written at the first sample at or past the predicted end of
// the exposure in progress, the state reaches the tracker as soon as the per-sample state
// would have: the samples an instant needs are never held back.
//
// Exposure ends are predicted from the unit's own CameraFrames (the newest end plus whole
// frame periods). Without frames (camera stopped, not started, or the unit's gateway on
// another host not yet matched) a state goes out once a frame period of samples has
// gathered. A batch never exceeds `max_samples` (the IDL bound) either way.
#pragma once

#include <cstddef>
#include <cstdint>

namespace lvt::mirror_controller {

class StateCadence {
 public:
  StateCadence(double frame_rate_hz, std::size_t max_samples);

  // A CameraFrame of this unit: its exposure end re-anchors the prediction (frames of one
  // camera are periodic; the newest one corrects any drift of the period).
  void OnFrame(std::int64_t t_exposure_end_ns);

  // The batch holds `pending` samples, the newest at `newest_ns`: true when it should be
  // written now. A true answer assumes it is written (the next exposure end becomes the one
  // to wait for). The first batch goes out at once.
  bool Due(std::size_t pending, std::int64_t newest_ns);

  std::int64_t period_ns() const { return period_ns_; }

 private:
  // The first predicted exposure end strictly after t (only with an anchor).
  std::int64_t NextEndAfter(std::int64_t t) const;

  std::int64_t period_ns_;
  std::size_t max_samples_;
  bool anchored_ = false;
  std::int64_t anchor_end_ns_ = 0;  // a known exposure end of this unit's camera
  std::int64_t next_end_ns_ = 0;    // the end the current batch waits for
  bool written_ = false;
  std::int64_t last_written_ns_ = 0;  // newest sample of the previous batch
};

}  // namespace lvt::mirror_controller
