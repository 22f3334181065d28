#include "frame_correction.h"

#include <bitset>
#include <cmath>

#include "photogrammetry/camera_model.h"

namespace lvt::camera_gateway {

std::string_view ToString(MarkerStatus status) {
  switch (status) {
    case MarkerStatus::kOk:
      return "ok";
    case MarkerStatus::kNotSeen:
      return "not_seen";
    case MarkerStatus::kLowIntensity:
      return "low_intensity";
    case MarkerStatus::kSaturated:
      return "saturated";
    case MarkerStatus::kOutsideLut:
      return "outside_lut";
  }
  return "unknown";
}

std::string_view ToString(InputReject reason) {
  switch (reason) {
    case InputReject::kNone:
      return "none";
    case InputReject::kWrongUnit:
      return "wrong_unit";
    case InputReject::kTooManyMarkers:
      return "too_many_markers";
    case InputReject::kMarkerIdOutOfRange:
      return "marker_id_out_of_range";
    case InputReject::kDuplicateMarker:
      return "duplicate_marker";
    case InputReject::kCoordinateOutOfRange:
      return "coordinate_out_of_range";
    case InputReject::kIntensityOutOfRange:
      return "intensity_out_of_range";
    case InputReject::kExposureInverted:
      return "exposure_inverted";
    case InputReject::kSampleTimeNotIncreasing:
      return "sample_time_not_increasing";
    case InputReject::kSampleTimeOutsideExposure:
      return "sample_time_outside_exposure";
    case InputReject::kFrameSeqNotIncreasing:
      return "frame_seq_not_increasing";
    case InputReject::kFrameSeqJump:
      return "frame_seq_jump";
  }
  return "unknown";
}

InputCheck InputChecker::Check(const RawFrame& frame) {
  const auto reject = [](InputReject reason, std::string detail) {
    return InputCheck{reason, std::move(detail)};
  };
  const auto at = [](std::size_t i, const char* field, long long value) {
    return "markers[" + std::to_string(i) + "]." + field + " = " + std::to_string(value);
  };
  if (frame.unit_id != unit_id_) {
    return reject(InputReject::kWrongUnit,
                  "unit_id = " + std::to_string(frame.unit_id) + ", this gateway serves unit " +
                      std::to_string(unit_id_));
  }
  if (frame.markers.size() > kMaxMarkers) {
    return reject(
        InputReject::kTooManyMarkers,
        std::to_string(frame.markers.size()) + " markers, at most " + std::to_string(kMaxMarkers));
  }
  if (frame.t_exposure_end_ns < frame.t_exposure_start_ns) {
    return reject(InputReject::kExposureInverted,
                  "t_exposure_end_ns " + std::to_string(frame.t_exposure_end_ns) +
                      " < t_exposure_start_ns " + std::to_string(frame.t_exposure_start_ns));
  }
  std::bitset<kMaxMarkers> seen;
  for (std::size_t i = 0; i < frame.markers.size(); ++i) {
    const RawMarkerSample& m = frame.markers[i];
    if (m.marker_id >= kMaxMarkers) {
      return reject(InputReject::kMarkerIdOutOfRange, at(i, "marker_id", m.marker_id));
    }
    if (seen.test(m.marker_id)) {
      return reject(InputReject::kDuplicateMarker, at(i, "marker_id", m.marker_id) + " again");
    }
    seen.set(m.marker_id);
    // u, v and intensity mean nothing for an undetected pulse (camera.idl), so only detected
    // markers are held to the detector's ranges.
    if (m.detected) {
      if (m.u_su > kMaxRawSu)
        return reject(InputReject::kCoordinateOutOfRange, at(i, "u_su", m.u_su));
      if (m.v_su > kMaxRawSu)
        return reject(InputReject::kCoordinateOutOfRange, at(i, "v_su", m.v_su));
      if (m.intensity > kMaxIntensity) {
        return reject(InputReject::kIntensityOutOfRange, at(i, "intensity", m.intensity));
      }
    }
    // Markers are pulsed one after another (thesis 1.4: a frame is "one sequential pass
    // through all LED markers"), so sample times increase strictly inside the exposure.
    if (i > 0 && m.t_sample_ns <= frame.markers[i - 1].t_sample_ns) {
      return reject(InputReject::kSampleTimeNotIncreasing,
                    at(i, "t_sample_ns", m.t_sample_ns) + " <= markers[" + std::to_string(i - 1) +
                        "].t_sample_ns " + std::to_string(frame.markers[i - 1].t_sample_ns));
    }
    if (m.t_sample_ns < frame.t_exposure_start_ns || m.t_sample_ns > frame.t_exposure_end_ns) {
      return reject(InputReject::kSampleTimeOutsideExposure,
                    at(i, "t_sample_ns", m.t_sample_ns) + " outside the exposure [" +
                        std::to_string(frame.t_exposure_start_ns) + ", " +
                        std::to_string(frame.t_exposure_end_ns) + "]");
    }
  }
  if (have_last_ && frame.source_id == last_source_ && frame.frame_seq <= last_seq_) {
    return reject(
        InputReject::kFrameSeqNotIncreasing,
        "frame_seq " + std::to_string(frame.frame_seq) + " after " + std::to_string(last_seq_));
  }
  if (have_last_ && frame.source_id == last_source_ &&
      frame.frame_seq - last_seq_ > kMaxFrameSeqGap) {
    return reject(InputReject::kFrameSeqJump,
                  "frame_seq " + std::to_string(frame.frame_seq) + " after " +
                      std::to_string(last_seq_) + ": more than " + std::to_string(kMaxFrameSeqGap) +
                      " frames lost at once is a corrupt counter");
  }
  if (have_last_ && frame.source_id == last_source_)
    frames_missing_ += frame.frame_seq - last_seq_ - 1;
  have_last_ = true;
  last_source_ = frame.source_id;
  last_seq_ = frame.frame_seq;
  return {};
}

UnitCorrection UnitCorrection::Uncorrected(double principal_distance_su) {
  UnitCorrection c;
  c.version = 0;
  c.intrinsics.principal_distance_su = principal_distance_su;
  c.intrinsics.principal_point_su = Eigen::Vector2d::Constant(photogrammetry::kSelspotCentreSu);
  c.source = "none (uncorrected)";
  return c;
}

CorrectedMarker CorrectMarker(const RawMarkerSample& raw,
                              const UnitCorrection& correction,
                              const Thresholds& thresholds) {
  CorrectedMarker out;
  out.marker_id = raw.marker_id;
  out.u_raw_su = raw.u_su;
  out.v_raw_su = raw.v_su;
  out.intensity = raw.intensity;
  out.t_sample_ns = raw.t_sample_ns;
  if (!raw.detected) {
    out.status = MarkerStatus::kNotSeen;
    return out;
  }
  const Eigen::Vector2d raw_su(raw.u_su, raw.v_su);
  const photogrammetry::CorrectionResult c = correction.table.Correct(raw_su);
  if (!c.usable()) {
    // kOutsideGrid (the 23 SU border) and kInvalidRegion (a square touching an invalid node)
    // both mean "in the invalid border of the table"; the other statuses cannot occur for a
    // checked frame.
    out.status = MarkerStatus::kOutsideLut;
    return out;
  }
  // Eq. 2.4 chain / 4.2.1: ubar = u - u_p + du, then u' = ubar / d.
  const Eigen::Vector2d corrected =
      photogrammetry::CorrectedFromRaw(correction.intrinsics, raw_su, c.correction_su);
  const Eigen::Vector2d normalized =
      photogrammetry::NormalizedFromCorrected(correction.intrinsics, corrected);
  out.u_corrected_su = corrected.x();
  out.v_corrected_su = corrected.y();
  out.u_normalized = normalized.x();
  out.v_normalized = normalized.y();
  if (raw.intensity >= thresholds.saturation_level) {
    out.status = MarkerStatus::kSaturated;
  } else if (raw.intensity < thresholds.min_intensity) {
    out.status = MarkerStatus::kLowIntensity;
  } else {
    out.status = MarkerStatus::kOk;
  }
  return out;
}

void CorrectFrame(const RawFrame& raw,
                  const UnitCorrection& correction,
                  const Thresholds& thresholds,
                  CorrectedFrame& out) {
  out.unit_id = raw.unit_id;
  out.frame_seq = raw.frame_seq;
  out.t_exposure_start_ns = raw.t_exposure_start_ns;
  out.t_exposure_end_ns = raw.t_exposure_end_ns;
  out.internal_calibration_version = correction.version;
  out.principal_distance_su = correction.intrinsics.principal_distance_su;
  out.markers.clear();
  out.status_counts.fill(0);
  out.markers.reserve(raw.markers.size());
  for (const RawMarkerSample& m : raw.markers) {
    out.markers.push_back(CorrectMarker(m, correction, thresholds));
    ++out.status_counts[static_cast<std::size_t>(out.markers.back().status)];
  }
}

}  // namespace lvt::camera_gateway
