// The intensity run of 3.3.1 in the virtual lab, solved by calibration::CalibrateIntensityBias
// (issue 14). The oracle is the lab itself, not its formulas: the same run with the bias
// switched off (sim/effects.h "intensity-bias") shows the noise floor, the scatter a perfect
// table would leave. The table is judged on positions it was not fitted to.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "calibration/intensity_calibration.h"
#include "config/lab_config.h"
#include "sim/calibration_run.h"
#include "sim/effects.h"
#include "sim/lab.h"
#include "sim/spec_toml.h"
#include "virtual_lab_spec.h"

namespace lvt::calibration {
namespace {

sim::LabSpec LoadLab() { return testing::LoadVirtualLab2(); }

struct HeldOut {
  double shift_rms_su = 0.0;     // measured shifts from the unfiltered reading
  double residual_rms_su = 0.0;  // left after the table fitted to the other positions
  int readings = 0;
};

// The filter run of unit 1; a table from the positions with (i + j) even, judged on the odd.
HeldOut RunAndJudge(const sim::LabSpec& spec) {
  sim::Lab lab(spec);
  sim::CalibrationRunOptions options;
  options.lvt = false;
  const sim::CalibrationRun run = sim::RunCalibration(lab, options);
  std::vector<IntensityRunReading> fit;
  std::map<int, std::vector<const sim::PlotterFilterRecord*>> check;
  for (const sim::PlotterFilterRecord& r : run.plotter_filter) {
    if (r.unit_id != 1) continue;
    const int position = calibration::IntensityRunPosition(r.node_i, r.node_j);
    if ((r.node_i + r.node_j) % 2 == 0) {
      fit.push_back({position, r.transmission, r.image.mean_su, r.image.intensity});
    } else {
      check[position].push_back(&r);
    }
  }
  const IntensityCalibrationResult table = CalibrateIntensityBias(fit);
  EXPECT_TRUE(table.ok) << table.reason;
  HeldOut out;
  double shift_sq = 0.0, residual_sq = 0.0;
  for (const auto& [position, readings] : check) {
    const sim::PlotterFilterRecord* reference = nullptr;
    for (const auto* r : readings)
      if (r->transmission == 1.0) reference = r;
    if (reference == nullptr) continue;
    const Eigen::Vector2d at_reference =
        table.table.Shift(reference->image.mean_su, reference->image.intensity);
    for (const auto* r : readings) {
      if (r == reference) continue;
      const Eigen::Vector2d shift = r->image.mean_su - reference->image.mean_su;
      const Eigen::Vector2d predicted =
          table.table.Shift(r->image.mean_su, r->image.intensity) - at_reference;
      shift_sq += shift.squaredNorm();
      residual_sq += (shift - predicted).squaredNorm();
      ++out.readings;
    }
  }
  out.shift_rms_su = std::sqrt(shift_sq / std::max(1, out.readings));
  out.residual_rms_su = std::sqrt(residual_sq / std::max(1, out.readings));
  return out;
}

TEST(IntensityBias, TableRemovesTheBiasDownToTheNoiseOnPositionsItWasNotFittedTo) {
  sim::LabSpec biased = LoadLab();
  biased.calibration.frames_per_observation = 100;
  sim::LabSpec clean = biased;
  ASSERT_TRUE(sim::SwitchOffEffect(clean, "intensity-bias"));
  const HeldOut b = RunAndJudge(biased);
  const HeldOut c = RunAndJudge(clean);
  std::printf(
      "[measured] intensity run, unit 1, %d held-out readings: bias on: shift %.3f SU rms, after "
      "the table %.3f SU; bias off (noise floor): shift %.3f SU, after the table %.3f SU\n",
      b.readings,
      b.shift_rms_su,
      b.residual_rms_su,
      c.shift_rms_su,
      c.residual_rms_su);
  ASSERT_GT(b.readings, 500);
  // The bias is there (several times the noise), and the table takes it out to within 1.3x of
  // what is left when the lab has none.
  EXPECT_GT(b.shift_rms_su, 4.0 * c.shift_rms_su);
  EXPECT_LT(b.residual_rms_su, 1.3 * c.shift_rms_su);
}

}  // namespace
}  // namespace lvt::calibration
