// Deterministic sample contents shared by the fixture program and the tests, so a reader
// can check every field it received against what the writer must have sent.
#pragma once

#include <cmath>
#include <vector>

#include "dds/sample_util.h"
#include "dds/topics.h"

namespace lvt::test {

inline int MarkersForUnit(int unit) { return 2 + unit; }

// Fills markers (storage) and frame for (unit, seq).
inline void MakeFrame(int unit,
                      uint64_t seq,
                      std::vector<lvt_CameraMarker>& markers,
                      lvt_CameraFrame& frame) {
  markers.assign(static_cast<size_t>(MarkersForUnit(unit)), lvt_CameraMarker{});
  const int64_t t0 = 1'000'000'000LL + static_cast<int64_t>(seq) * 5'000'000LL;
  for (size_t k = 0; k < markers.size(); ++k) {
    auto& m = markers[k];
    m.marker_id = static_cast<uint16_t>(unit * 10 + static_cast<int>(k));
    m.status = lvt_MARKER_OK;
    m.u_raw_su = static_cast<uint16_t>((seq * 7 + k * 13) % 4096);
    m.v_raw_su = static_cast<uint16_t>((seq * 11 + k * 17) % 4096);
    m.intensity = static_cast<uint8_t>(k % 16);
    m.u_corrected_su = m.u_raw_su - 2048.0 + 0.25;
    m.v_corrected_su = m.v_raw_su - 2048.0 - 0.25;
    m.u_normalized = m.u_corrected_su / 3000.0;
    m.v_normalized = m.v_corrected_su / 3000.0;
    m.t_sample_ns = t0 + static_cast<int64_t>(k) * 100'000;  // pulses ~100 us apart
  }
  frame = lvt_CameraFrame{};
  frame.unit_id = unit;
  frame.frame_seq = seq;
  frame.t_exposure_start_ns = t0;
  frame.t_exposure_end_ns = t0 + static_cast<int64_t>(markers.size()) * 100'000;
  frame.internal_calibration_version = 3;
  frame.principal_distance_su = 3000.0;
  dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
}

// A calibration whose LUT fills a full 51 x 51 grid (the thesis' size: ~41 KB of
// corrections, so the sample is fragmented on the wire).
struct CalibrationStorage {
  std::vector<double> du, dv;
  std::vector<lvt_EncoderHarmonic> harmonics;
};

inline void MakeCalibration(int unit,
                            uint32_t version,
                            CalibrationStorage& s,
                            lvt_UnitCalibration& c) {
  c = lvt_UnitCalibration{};
  c.unit_id = unit;
  c.version = version;
  c.t_created_ns = 42;
  (void)dds::SetString(c.internal_calibration_file, "calib/unit-internal.json");
  (void)dds::SetString(c.lvt_calibration_file, "calib/unit-lvt.json");
  c.principal_distance_su = 3000.5;
  c.principal_point_su[0] = 2047.5;
  c.principal_point_su[1] = 2049.0;
  c.grid_columns = 51;
  c.grid_rows = 51;
  c.grid_step_su[0] = c.grid_step_su[1] = 81.9;
  s.du.resize(51 * 51);
  s.dv.resize(51 * 51);
  for (size_t i = 0; i < s.du.size(); ++i) {
    s.du[i] = std::sin(0.01 * static_cast<double>(i)) + unit;
    s.dv[i] = std::cos(0.01 * static_cast<double>(i)) - version;
  }
  dds::BorrowSequence(c.correction_u_su, std::span<double>(s.du));
  dds::BorrowSequence(c.correction_v_su, std::span<double>(s.dv));
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) {
      c.mirror_from_camera_rotation[3 * r + col] = r == col ? 1.0 : 0.0;
      c.mirror_from_global_rotation[3 * r + col] = r == col ? -1.0 : 0.0;
    }
  }
  c.x_cm_m[2] = 0.12;
  c.x_om_m[0] = 1.5 * unit;
  c.gamma_rad = M_PI / 4;
  c.encoder_zero_rad = 0.001 * version;
  s.harmonics = {{1, 1e-5, -2e-5}, {2, 3e-6, 0.0}};
  dds::BorrowSequence(c.encoder_harmonics, std::span<lvt_EncoderHarmonic>(s.harmonics));
}

}  // namespace lvt::test
