// libFuzzer target for the unit calibration files (common/io/unit_calibration.h,
// docs/calibration.md "Unit calibration files"): any text goes to both JSON readers,
// lvt::io::ParseInternalCalibration (unit<ID>-internal.json) and
// lvt::io::ParseLvtUnitCalibration (unit<ID>-lvt.json). Each must give a usable file or an
// IoStatus naming the file and key, never throw, crash or allocate without bound. A file a
// reader accepts must read back after Format* (what the writer emits for it is a valid file).
// Built by tests/fuzz/CMakeLists.txt (-DLVT_FUZZ=ON); run with tests/fuzz/run.sh unit_calibration.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "io/unit_calibration.h"

volatile std::uint64_t lvt_unit_calibration_fuzz_sink = 0;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

[[noreturn]] void Fail(const char* what, const lvt::io::IoStatus& status) {
  std::fprintf(stderr, "%s: %s\n", what, status.ToString().c_str());
  std::abort();
}

std::uint64_t Internal(std::string_view text) {
  const lvt::io::InternalCalibrationFileResult read =
      lvt::io::ParseInternalCalibration(text, "unit1-internal.json");
  if (!read.usable()) {
    if (read.status.message.empty())
      Fail("ParseInternalCalibration: error without message", read.status);
    return read.status.ToString().size();
  }
  const std::string formatted = lvt::io::FormatInternalCalibration(read.data);
  const lvt::io::InternalCalibrationFileResult again =
      lvt::io::ParseInternalCalibration(formatted, "again-internal.json");
  if (!again.usable()) Fail("accepted internal calibration does not read back", again.status);
  return formatted.size();
}

std::uint64_t Lvt(std::string_view text) {
  const lvt::io::LvtUnitCalibrationFileResult read =
      lvt::io::ParseLvtUnitCalibration(text, "unit1-lvt.json");
  if (!read.usable()) {
    if (read.status.message.empty())
      Fail("ParseLvtUnitCalibration: error without message", read.status);
    return read.status.ToString().size();
  }
  const std::string formatted = lvt::io::FormatLvtUnitCalibration(read.data);
  const lvt::io::LvtUnitCalibrationFileResult again =
      lvt::io::ParseLvtUnitCalibration(formatted, "again-lvt.json");
  if (!again.usable()) Fail("accepted LVT unit calibration does not read back", again.status);
  return formatted.size();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  lvt_unit_calibration_fuzz_sink = Internal(text) + Lvt(text);
  return 0;
}
