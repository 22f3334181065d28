// LVT bundle adjustment on the thesis-sized problem (2 units, 5 placements x 3 table angles x
// 16 markers = 240 points, each at 3 mirror angles) and on a 4-unit, 20-placement lab. The
// thesis' numerical method took about 4 hours on a SUN 3/160 (6.2.2); the counters print
// our seconds and the ratio.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>

#include "calibration/lvt_calibration.h"
#include "lvt_scenario.h"

namespace {

constexpr double kThesisSeconds = 4.0 * 3600.0;

void RunLvt(benchmark::State& state, int units, int placements) {
  lvt::calibration::testing::ScenarioOptions so;
  so.num_units = units;
  so.num_placements = placements;
  const auto sc = lvt::calibration::testing::MakeLvtScenario(42, so);
  lvt::calibration::LvtCalibrationResult last;
  double total_s = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    last = lvt::calibration::CalibrateLvt(sc.problem);
    total_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // (Not DoNotOptimize(last.rms_su): benchmark 1.7's "+r" constraint garbles doubles.)
    benchmark::DoNotOptimize(last.iterations);
  }
  const double seconds = total_s / static_cast<double>(state.iterations());
  std::printf(
      "LVT %d units x %d placements: %zu observations, %.3f s per calibration, "
      "thesis 4 h / this = %.0f, rms %.3f SU, verdict %s\n",
      units,
      placements,
      sc.problem.observations.size(),
      seconds,
      kThesisSeconds / seconds,
      last.rms_su,
      lvt::calibration::ToString(last.verdict));
  state.counters["observations"] = static_cast<double>(sc.problem.observations.size());
  state.counters["rms_su"] = last.rms_su;
  state.counters["usable"] = last.usable() ? 1.0 : 0.0;
  state.counters["iterations"] = last.iterations;
  state.counters["seconds"] = seconds;
  state.counters["thesis_4h_over_this"] = kThesisSeconds / seconds;
}

void BM_LvtThesisSized(benchmark::State& state) { RunLvt(state, 2, 5); }
void BM_Lvt4Units20Placements(benchmark::State& state) { RunLvt(state, 4, 20); }

BENCHMARK(BM_LvtThesisSized)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Lvt4Units20Placements)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
