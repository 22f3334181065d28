// UnitCalibration on the wire (idl/lvt/calibration.idl) <-> the unit calibration files
// (io/unit_calibration.h). The calibrator and `lvt calib publish` turn files into samples; the
// camera gateway (internal table), the tracker and the mirror controller (LVT model) turn
// samples back into the same in-memory form they get from reading the files, so every service
// has exactly one code path from "a calibration" to "the numbers it computes with".
//
// Wire conventions beyond the IDL comments: the correction grid is always the thesis' 51 x 51
// table (origin and step are checked against InternalCorrectionTable); an invalid node (the
// outer rings, 4.2.1) is sent as NaN in both correction sequences; one encoder harmonic is
// carried (the file format's one), as the first EncoderHarmonic entry.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "io/unit_calibration.h"
#include "lvt/calibration.h"

namespace lvt::wire {

// One unit's calibration as the services use it.
struct UnitCalibrationData {
  int unit_id = 0;
  std::uint32_t version = 0;      // >= 1; files loaded at start-up count as version 1
  std::int64_t t_created_ns = 0;  // lab clock, ns
  std::string internal_calibration_file;
  std::string lvt_calibration_file;
  std::string source_digest;  // FNV-1a 64 hex of the two files (config::ConfigHash); may be empty
  io::InternalCalibrationFile internal;
  io::LvtUnitCalibrationFile lvt;
};

// A UnitCalibration sample ready for Writer::Write. It owns the storage its sequences point
// at (dds::BorrowSequence), so it is neither copied nor moved.
class UnitCalibrationSample {
 public:
  UnitCalibrationSample() = default;
  UnitCalibrationSample(const UnitCalibrationSample&) = delete;
  UnitCalibrationSample& operator=(const UnitCalibrationSample&) = delete;
  const lvt_UnitCalibration& sample() const { return sample_; }

 private:
  friend bool ToSample(const UnitCalibrationData&, UnitCalibrationSample&, std::string&);
  lvt_UnitCalibration sample_{};
  std::vector<double> correction_u_su_;
  std::vector<double> correction_v_su_;
  std::vector<lvt_EncoderHarmonic> harmonics_;
};

// Fills `out`. Returns false with `error` set when a string is longer than its IDL bound or
// the unit id / version is not valid on the wire.
bool ToSample(const UnitCalibrationData& data, UnitCalibrationSample& out, std::string& error);

// Validates and converts a received sample. Never throws: a bad sample (unit id < 1, version
// 0, grid not 51 x 51 at the thesis' spacing, sequences of the wrong length, non-finite
// values, rotations not orthonormal, principal distance <= 0) gives false and an `error` that
// names the field.
bool FromSample(const lvt_UnitCalibration& sample, UnitCalibrationData& data, std::string& error);

// Loads the two files named in a lab config's [[unit]] (internal_calibration, lvt_calibration)
// as version 1, made (t_created_ns) when the newer of them was last written. Either path may be
// empty: that part stays default (an uncalibrated camera: zero table; identity LVT model) and
// `has_internal` / `has_lvt` say what was loaded.
struct LoadedUnitCalibration {
  UnitCalibrationData data;
  bool has_internal = false;
  bool has_lvt = false;
  bool ok = true;
  bool wrong_unit = false;  // !ok because a file says it is another unit's
  std::string error;        // names the file and key when !ok
};
LoadedUnitCalibration LoadUnitCalibrationFiles(int unit_id,
                                               const std::string& internal_path,
                                               const std::string& lvt_path);

}  // namespace lvt::wire
