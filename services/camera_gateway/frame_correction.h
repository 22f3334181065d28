// The camera gateway's logic without DDS (camera_gateway_core): checking a raw frame from a
// driver, and correcting it with the unit's internal calibration into the content of a
// lvt::CameraFrame (docs/camera-gateway.md).
//
// Chain per marker (thesis 2.1.3 and 4.2.1):
//   raw (u, v) SU  --table-->  (du, dv) by the shape functions of its grid square
//   ubar = u - u_p + du,  vbar = v - v_p + dv           (corrected SU, about the principal point)
//   u' = ubar / d,        v' = vbar / d                 (eqs. 2.8/2.9 with eq. 2.6: ubar = d
//   x_c/z_c)
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "photogrammetry/camera_model.h"
#include "photogrammetry/lut_correction.h"
#include "raw_frame.h"

namespace lvt::camera_gateway {

// Same values and order as lvt::MarkerStatus (idl/lvt/types.idl), so a cast maps one to the
// other; checked by a static_assert where both are visible (gateway.cpp).
enum class MarkerStatus : int {
  kOk = 0,
  kNotSeen = 1,
  kLowIntensity = 2,
  kSaturated = 3,
  kOutsideLut = 4,
};
inline constexpr int kMarkerStatusCount = 5;
// Metric label of each status: "ok", "not_seen", "low_intensity", "saturated", "outside_lut".
std::string_view ToString(MarkerStatus status);

// SELSPOT II limits the gateway enforces on its input (idl/lvt/types.idl, camera.idl).
inline constexpr std::size_t kMaxMarkers = 128;  // MAX_MARKERS
inline constexpr int kMaxRawSu = 4095;           // 12-bit detector coordinates
inline constexpr int kMaxIntensity = 15;         // 4-bit intensity

// [services.camera_gateway] thresholds (docs/camera-gateway.md gives the reasons for the
// defaults).
struct Thresholds {
  // A detected marker with intensity below this is MARKER_LOW_INTENSITY. Default 1: the
  // detector's own floor; every reading it reports (1..15) is used, since the thesis' noise
  // at intensity 1 (figure 3.2, ~5 SU) is random and the tracker weighs it by redundancy.
  int min_intensity = 1;
  // A detected marker with intensity >= this is MARKER_SATURATED. Default 16 = off: the
  // 4-bit reading tops out at 15 for both "full scale" and "saturated", and SELSPOT II's
  // intensity servo keeps LEDs out of saturation (thesis 1.4), so 15 alone
  // does not prove a biased centroid. A lab whose driver reports saturation as 15 sets 15.
  int saturation_level = 16;
};

// Why a whole input frame was refused. A refused frame is counted and logged, never
// published, and never changes the gateway's state (the next good frame is handled as if the
// bad one had not arrived).
enum class InputReject : int {
  kNone = 0,
  kWrongUnit,                // unit_id is not this gateway's unit
  kTooManyMarkers,           // more than MAX_MARKERS markers
  kMarkerIdOutOfRange,       // marker_id >= MAX_MARKERS
  kDuplicateMarker,          // one marker_id twice in a frame
  kCoordinateOutOfRange,     // a detected marker with u or v beyond 0..4095
  kIntensityOutOfRange,      // a detected marker with intensity beyond 0..15
  kExposureInverted,         // t_exposure_end_ns < t_exposure_start_ns
  kSampleTimeNotIncreasing,  // marker sample times not strictly increasing (pulse order)
  kSampleTimeOutsideExposure,
  kFrameSeqNotIncreasing,  // frame_seq equal to or below the last accepted one of its source
  kFrameSeqJump,           // frame_seq more than kMaxFrameSeqGap past the last accepted one
};
inline constexpr int kInputRejectCount = 12;
// A gap in frame_seq larger than this (about 58 days of frames at 200 Hz) is a corrupt
// counter, not lost frames: accepting it would make every later frame "not increasing".
inline constexpr std::uint64_t kMaxFrameSeqGap = 1'000'000'000;
// Metric label: "wrong_unit", "too_many_markers", ... (snake case of the name).
std::string_view ToString(InputReject reason);

struct InputCheck {
  InputReject reason = InputReject::kNone;
  std::string detail;  // what exactly, for the log: "markers[3].u_su = 5000"
  bool ok() const { return reason == InputReject::kNone; }
};

// Checks frames of one unit in arrival order. frame_seq must increase per source (gaps are
// lost frames, allowed and counted); a new source_id (a restarted camera or virtual lab)
// starts a new sequence, so a restart is not mistaken for a counter going backwards.
class InputChecker {
 public:
  explicit InputChecker(int unit_id) : unit_id_(unit_id) {}

  // Checks `frame`; when it is accepted, it becomes the reference for the next one.
  InputCheck Check(const RawFrame& frame);

  // Frames missing between accepted frames of one source (sum of frame_seq gaps).
  std::uint64_t frames_missing() const { return frames_missing_; }

 private:
  int unit_id_;
  bool have_last_ = false;
  std::uint64_t last_source_ = 0;
  std::uint64_t last_seq_ = 0;
  std::uint64_t frames_missing_ = 0;
};

// The internal calibration the gateway corrects with: intrinsics, table and version.
struct UnitCorrection {
  // lvt::UnitCalibration.version; 0 = no calibration (uncorrected, nominal intrinsics).
  std::uint32_t version = 0;
  photogrammetry::CameraIntrinsics intrinsics;
  // The thesis' default table (zero correction, outer two rings invalid) when uncorrected:
  // without a calibration the border is as unusable as with one (4.2.1), so OUTSIDE_LUT keeps
  // its meaning.
  photogrammetry::InternalCorrectionTable table;
  std::string source;  // file or topic it came from, for logs

  bool corrected() const { return version > 0; }

  // No internal calibration: principal point at the detector centre (2048, 2048) and the
  // given nominal principal distance.
  static UnitCorrection Uncorrected(double principal_distance_su);
};

struct CorrectedMarker {
  std::uint16_t marker_id = 0;
  MarkerStatus status = MarkerStatus::kNotSeen;
  std::uint16_t u_raw_su = 0;
  std::uint16_t v_raw_su = 0;
  std::uint8_t intensity = 0;
  // NaN when the marker was not corrected (NOT_SEEN, OUTSIDE_LUT): no number is better than
  // a wrong one that a careless reader might use.
  double u_corrected_su = std::numeric_limits<double>::quiet_NaN();
  double v_corrected_su = std::numeric_limits<double>::quiet_NaN();
  double u_normalized = std::numeric_limits<double>::quiet_NaN();
  double v_normalized = std::numeric_limits<double>::quiet_NaN();
  std::int64_t t_sample_ns = 0;
};

// Content of one lvt::CameraFrame.
struct CorrectedFrame {
  int unit_id = 0;
  std::uint64_t frame_seq = 0;
  std::int64_t t_exposure_start_ns = 0;
  std::int64_t t_exposure_end_ns = 0;
  std::uint32_t internal_calibration_version = 0;
  double principal_distance_su = 0.0;
  std::vector<CorrectedMarker> markers;
  std::array<int, kMarkerStatusCount> status_counts{};  // markers per MarkerStatus
};

// Status of one detected marker, in this precedence: not detected -> NOT_SEEN; outside the
// valid part of the table -> OUTSIDE_LUT (it cannot be corrected at all); intensity >=
// saturation_level -> SATURATED; intensity < min_intensity -> LOW_INTENSITY; else OK.
// SATURATED and LOW_INTENSITY markers still carry their corrected coordinates (informative,
// e.g. for the pointing law), but only OK markers may be used for reconstruction.
// Precondition: `raw` passed InputChecker (coordinates 0..4095).
CorrectedMarker CorrectMarker(const RawMarkerSample& raw,
                              const UnitCorrection& correction,
                              const Thresholds& thresholds);

// Corrects a checked frame. Markers keep their order (pulse order).
void CorrectFrame(const RawFrame& raw,
                  const UnitCorrection& correction,
                  const Thresholds& thresholds,
                  CorrectedFrame& out);

}  // namespace lvt::camera_gateway
