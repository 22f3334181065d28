// libFuzzer target for the calibration-data reader (common/io/calibration_data.h,
// docs/calibration-data.md): any text goes to lvt::io::ParseCalibrationData, which must give a
// usable file or an IoStatus naming the file, line and column, never crash, and never allocate
// without bound. A file it accepts must come back byte for byte from FormatCalibrationData and
// a second read (the format is documented as round-trip exact).
// Built by tests/fuzz/CMakeLists.txt (-DLVT_FUZZ=ON); run with tests/fuzz/run.sh calibration_data.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "io/calibration_data.h"

volatile std::uint64_t lvt_calibration_data_fuzz_sink = 0;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const lvt::io::CalibrationDataResult read = lvt::io::ParseCalibrationData(text, "fuzz.csv");
  if (!read.usable()) {
    // An error must say something.
    if (read.status.message.empty()) {
      std::fprintf(stderr, "ParseCalibrationData refused the input without a message\n");
      std::abort();
    }
    lvt_calibration_data_fuzz_sink = read.status.ToString().size();
    return 0;
  }
  const std::string formatted = lvt::io::FormatCalibrationData(read.data);
  const lvt::io::CalibrationDataResult again = lvt::io::ParseCalibrationData(formatted, "again");
  if (!again.usable()) {
    std::fprintf(stderr,
                 "accepted file does not read back after formatting: %s\n",
                 again.status.ToString().c_str());
    std::abort();
  }
  if (lvt::io::FormatCalibrationData(again.data) != formatted) {
    std::fprintf(stderr, "accepted file is not byte-stable after a second round trip\n");
    std::abort();
  }
  lvt_calibration_data_fuzz_sink =
      formatted.size() + read.data.plotter.size() + read.data.lvt.size();
  return 0;
}
