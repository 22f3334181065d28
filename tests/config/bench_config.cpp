// Lab config validation cost (issue 11: "config checks must be linear in the config's size,
// and a list past MAX_MARKERS is refused at once"). build/bin/bench_config prints the time of
// config::ParseLabConfig for: the shipped 4-unit virtual lab; the largest lab the limits
// allow (16 units, 32 bodies sharing the 128 SELSPOT channels; and one body of all 128); and
// a [[body]] with 10000 marker ids, which took over 20 s at 40abead and is now refused.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "config/lab_config.h"

namespace {

std::string Units(int n) {
  std::string out = "[lab]\nname = \"bench\"\ndds_domain = 0\n";
  for (int id = 1; id <= n; ++id) {
    out += "[[unit]]\nid = " + std::to_string(id) + "\ncamera = \"selspot-" + std::to_string(id) +
           "\"\nframe_rate_hz = 200.0\nencoder_rate_hz = 1000.0\n[unit.mirror_drive]\n"
           "max_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\nsoft_limit_min_rad = -3.1\n"
           "soft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n";
  }
  return out;
}

// `bodies` bodies of `per_body` markers each, ids 0.. in order, on a small helix (no three
// markers on one line).
std::string Bodies(int bodies, int per_body) {
  std::string out;
  int id = 0;
  for (int b = 0; b < bodies; ++b) {
    std::string ids, points;
    for (int k = 0; k < per_body; ++k, ++id) {
      ids += (k ? ", " : "") + std::to_string(id % 128);
      std::ostringstream p;
      p << (k ? ", " : "") << "[" << 0.1 * std::cos(0.7 * k) << ", " << 0.1 * std::sin(0.7 * k)
        << ", " << 0.01 * k << "]";
      points += p.str();
    }
    out += "[[body]]\nname = \"body" + std::to_string(b) + "\"\nmarker_ids = [" + ids +
           "]\nmarkers_m = [" + points + "]\n";
  }
  return out;
}

void Validate(benchmark::State& state,
              const std::string& text,
              bool expect_usable,
              const std::string& folder = "/tmp") {
  for (auto _ : state) {
    const lvt::config::ConfigResult r = lvt::config::ParseLabConfig(text, "bench.toml", folder);
    if (r.usable() != expect_usable) {
      state.SkipWithError(("unexpected result: " + r.ErrorText()).c_str());
      return;
    }
    benchmark::DoNotOptimize(r);
  }
  state.counters["bytes"] = static_cast<double>(text.size());
}

void BM_ShippedFourUnitLab(benchmark::State& state) {
  const char* source = std::getenv("LVT_SOURCE_DIR");
  const std::string folder = std::string(source ? source : ".") + "/deploy/labs";
  std::ifstream in(folder + "/virtual-lab-4.toml");
  std::stringstream text;
  text << in.rdbuf();
  if (text.str().empty()) {
    state.SkipWithError("deploy/labs/virtual-lab-4.toml not found: set LVT_SOURCE_DIR");
    return;
  }
  Validate(state, text.str(), true, folder);
}
void BM_Largest_16Units_32BodiesOf4(benchmark::State& state) {
  Validate(state, Units(16) + Bodies(32, 4), true);
}
void BM_Largest_16Units_OneBodyOf128(benchmark::State& state) {
  Validate(state, Units(16) + Bodies(1, 128), true);
}
void BM_OverLong_OneBodyOf10000Ids(benchmark::State& state) {
  Validate(state, Units(2) + Bodies(1, 10000), false);
}

BENCHMARK(BM_ShippedFourUnitLab)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Largest_16Units_32BodiesOf4)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Largest_16Units_OneBodyOf128)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OverLong_OneBodyOf10000Ids)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
