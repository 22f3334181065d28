// bench_live_scale: the live tracker as a lab grows (issue 17's scale goal; not a test).
//
// For 1, 2, 4 and 8 units x 64 markers (16 rigid bodies of 4) at 1 kHz frames it starts
// lvt-tracker as a child process with a lab config and calibration files of a known geometry
// (units facing each other across the volume, tests/tracker/synthetic.h UnitsFacingAcross),
// plays every unit's camera gateway and mirror controller from this process (live_harness.h)
// and prints, per row: the instants it kept (received / published, and complete: every marker,
// every unit, none stale), the tracker's CPU from /proc over the measured frame sets (% of one
// core, us per instant, ns per unit-marker), and the latency from the last CameraFrame write
// to Markers3D taken (p50, p99). The goals beside them: CPU under 50 % of a core at 8 units,
// p99 under 2 ms, cost no faster than linear in units x markers. It judges nothing: the exit
// code says only whether every row ran. DDS domain 120; only the processes it started are
// signalled, by PID.
//
//   build/bin/bench_live_scale                      # 1,2,4,8 units x 64 markers, 1 kHz, 4 s each
//   build/bin/bench_live_scale --units 2,8 --markers 32 --rate 200 --seconds 8 --keep
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "dds/profile.h"
#include "live_harness.h"

namespace {

using namespace lvt;
using namespace lvt::bench;

constexpr int kDomain = 120;  // docs/architecture.md: benchmarks 120-124

struct Options {
  std::vector<int> units = {1, 2, 4, 8};
  int markers = 64;
  double rate_hz = 1000.0;
  double seconds = 4.0;
  double warmup_s = 0.5;
  std::string tracker_exe = (SelfDir() / "lvt-tracker").string();
  bool keep = false;
};

int Usage(const char* argv0, int code) {
  std::printf(
      "usage: %s [--units 1,2,4,8] [--markers 64] [--rate 1000] [--seconds 4] [--warmup 0.5]\n"
      "          [--tracker PATH] [--keep]\n"
      "  the live tracker's CPU, kept instants and latency for each number of units (domain "
      "%d)\n",
      argv0,
      kDomain);
  return code;
}

// Returns an exit code when the arguments are not usable.
std::optional<int> Parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") return Usage(argv[0], 0);
    if (a == "--keep") {
      o.keep = true;
      continue;
    }
    if (i + 1 >= argc) return Usage(argv[0], 2);
    const std::string v = argv[++i];
    try {
      if (a == "--units") {
        o.units.clear();
        std::stringstream list(v);
        for (std::string n; std::getline(list, n, ',');) o.units.push_back(std::stoi(n));
      } else if (a == "--markers") {
        o.markers = std::stoi(v);
      } else if (a == "--rate") {
        o.rate_hz = std::stod(v);
      } else if (a == "--seconds") {
        o.seconds = std::stod(v);
      } else if (a == "--warmup") {
        o.warmup_s = std::stod(v);
      } else if (a == "--tracker") {
        o.tracker_exe = v;
      } else {
        return Usage(argv[0], 2);
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "bad value for %s: %s\n", a.c_str(), v.c_str());
      return 2;
    }
  }
  bool ok = !o.units.empty() && o.markers >= kMarkersPerBody && o.markers <= 128 &&
            o.markers % kMarkersPerBody == 0 && o.rate_hz >= 10.0 && o.rate_hz <= 1000.0 &&
            o.seconds > 0.0 && o.seconds <= 30.0 && o.warmup_s >= 0.0 && o.warmup_s < o.seconds;
  for (int n : o.units) ok = ok && n >= 1 && n <= 16;
  if (!ok) {
    std::fprintf(stderr,
                 "--units 1-16 each, --markers a multiple of 4 up to 128, --rate 10-1000 Hz, "
                 "--seconds (0, 30], --warmup [0, seconds)\n");
    return 2;
  }
  return std::nullopt;
}

struct Row {
  int units = 0;
  LiveResult live;
};

void PrintTable(const Options& o, const std::vector<Row>& rows) {
  std::printf(
      "\nLive tracker, %d markers (%d bodies of 4) at %.0f Hz, %.1f s per row, first %.1f s "
      "skipped; CPU of lvt-tracker from /proc over the measured frame sets\n",
      o.markers,
      o.markers / kMarkersPerBody,
      o.rate_hz,
      o.seconds,
      o.warmup_s);
  std::printf(
      "| units | instants | received | complete | tracker %% core | us CPU / instant | "
      "ns CPU / unit-marker | vs the reference | p50 us | p99 us | late ticks |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  // The reference for growth: the first row with two or more units (one unit triangulates
  // nothing, so its bodies all take the expensive refused direct pose: not comparable).
  const auto us_per_instant_of = [](const LiveResult& l) {
    return l.published > 0 ? 1e6 * l.tracker_cpu_s / static_cast<double>(l.published) : NAN;
  };
  double reference = NAN;
  for (const Row& r : rows) {
    if (r.units >= 2) {
      reference = us_per_instant_of(r.live) * 1e3 / (r.units * o.markers);
      break;
    }
  }
  for (const Row& r : rows) {
    const LiveResult& l = r.live;
    const double cpu_pct = l.measured_s > 0 ? 100.0 * l.tracker_cpu_s / l.measured_s : NAN;
    const double us_per_instant = us_per_instant_of(l);
    const double ns_per_unit_marker = us_per_instant * 1e3 / (r.units * o.markers);
    std::printf("| %d | %zu | %zu | %zu | %.1f | %.0f | %.0f | %.2fx | %.0f | %.0f | %zu |\n",
                r.units,
                l.published,
                l.received,
                l.complete,
                cpu_pct,
                us_per_instant,
                ns_per_unit_marker,
                ns_per_unit_marker / reference,
                l.latency_us.p50,
                l.latency_us.p99,
                l.late_ticks);
  }
  std::printf(
      "goals (issue 17): every instant kept; at 8 units the tracker under 50 %% of a core and "
      "p99 under 2000 us; ns per unit-marker not growing with the units\n");
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const auto code = Parse(argc, argv, o)) return *code;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGHUP, OnSignal);
  setenv("CYCLONEDDS_URI", dds::LoopbackProfileUri().c_str(), 0);
  std::printf("bench_live_scale: CYCLONEDDS_URI=%s\n  tracker %s\n  load average %s\n",
              std::getenv("CYCLONEDDS_URI"),
              o.tracker_exe.c_str(),
              LoadAverage().c_str());
  const std::int64_t period_ns = std::llround(1e9 / o.rate_hz);
  const int count = static_cast<int>(std::llround(o.seconds * o.rate_hz));
  const auto warmup = static_cast<std::size_t>(std::llround(o.warmup_s * o.rate_hz));
  std::vector<Row> rows;
  int failures = 0;
  for (int n : o.units) {
    ScratchDir dir;
    dir.keep = o.keep;
    const Scene scene =
        MakeScene(tracker::testing::UnitsFacingAcross(n), o.markers / kMarkersPerBody);
    if (const std::string e = WriteCalibrationFiles(scene, dir.path()); !e.empty()) {
      std::fprintf(stderr, "cannot write the calibration files: %s\n", e.c_str());
      return 1;
    }
    std::printf(
        "%d units x %d markers: lvt-tracker live, %d frame sets ...\n", n, o.markers, count);
    std::fflush(stdout);
    Row row;
    row.units = n;
    row.live = RunLive(scene,
                       MakeFrameSets(scene, period_ns, count),
                       o.rate_hz,
                       period_ns,
                       kDomain,
                       warmup,
                       o.tracker_exe,
                       dir.path());
    if (!row.live.ok) {
      std::printf("  live: %s\n", row.live.error.c_str());
      ++failures;
    }
    std::printf("  tracker: %s\n  tracker: %s\n",
                row.live.tracker_summary.c_str(),
                row.live.tracker_stopped.c_str());
    if (o.keep) std::printf("  logs kept in %s\n", dir.path().c_str());
    rows.push_back(std::move(row));
  }
  PrintTable(o, rows);
  std::printf("load average %s\n", LoadAverage().c_str());
  return failures == 0 ? 0 : 1;
}
