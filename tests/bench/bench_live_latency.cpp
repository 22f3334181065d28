// bench_live_latency: end-to-end latency of the live path (issue 6 benchmark, not a test).
//
// For each frame rate (200 Hz, 1000 Hz) it starts lvt-tracker as a child process with its own
// lab config (2 units, 8 rigid bodies x 4 markers) and LVT calibration files of a known
// geometry (tests/tracker/synthetic.h), plays the two camera gateways and mirror controllers
// itself at that rate (CameraFrame with 32 markers per unit, every marker seen by both units;
// MirrorState with the encoder samples up to the frame), and measures, on the lab clock
// (CLOCK_REALTIME, as every service), the time from the write of an instant's last
// CameraFrame to the reception of its Markers3D. Beside it: ddsperf's one-way latency measured
// in the same run on the same loopback profile, and TrackerCore's compute time per frame set
// on the same frames in this process. Bounded in time; it signals only the processes it
// started, by PID. docs/benchmarks.md has the command and a measured table.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>
#include <regex>
#include <span>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../runtime/process_util.h"
#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "io/unit_calibration.h"
#include "live_harness.h"
#include "synthetic.h"
#include "tracker_core.h"

namespace {

using namespace lvt;
using namespace lvt::bench;
using namespace std::chrono_literals;
using test::ReadText;

constexpr int kBodies = 8;
constexpr int kMarkers = kBodies * kMarkersPerBody;  // per unit view: 2 units x 32 markers

// ---------------------------------------------------------------------------------------------
// ddsperf one-way latency (it reports half the round trip of ping -> pong -> ping).

struct DdsperfResult {
  bool ok = false;
  std::string error;
  int windows = 0;      // 1 s reports used (the first, with discovery, is skipped)
  double p50_us = NAN;  // median over the windows of each window's median
  double p99_us = NAN;  // median over the windows of each window's p99
  double max_us = NAN;  // worst over the windows
  long roundtrips = 0;
};

DdsperfResult RunDdsperf(const std::string& ddsperf,
                         int domain,
                         double rate_hz,
                         int size_bytes,
                         int seconds,
                         const std::filesystem::path& dir) {
  DdsperfResult r;
  const std::string d = std::to_string(domain);
  const std::string tag = rate_hz > 0.0 ? std::to_string(static_cast<int>(rate_hz)) : "b2b";
  Process pong({ddsperf, "-i", d, "-D", std::to_string(seconds + 4), "pong"},
               dir / ("ddsperf-pong-" + tag + ".log"));
  if (!pong.started()) {
    r.error = "cannot start " + ddsperf;
    return r;
  }
  // rate_hz = 0: back-to-back (the next ping when the pong is back), as STACK-NOTES measured.
  std::vector<std::string> ping_args = {
      ddsperf, "-i", d, "-D", std::to_string(seconds + 1), "ping"};
  if (rate_hz > 0.0) ping_args.push_back(std::to_string(static_cast<int>(rate_hz)) + "Hz");
  ping_args.insert(ping_args.end(), {"size", std::to_string(size_bytes)});
  Process ping(ping_args, dir / ("ddsperf-ping-" + tag + ".log"));
  if (!ping.Wait(std::chrono::seconds(seconds + 15))) ping.Stop(SIGKILL, 1s);
  pong.Stop(SIGTERM, 3s);
  const std::string text = ping.output();
  static const std::regex line(
      R"(size (\d+) mean ([0-9.]+)us min ([0-9.]+)us 50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt (\d+))");
  std::vector<double> p50, p99;
  double worst = 0.0;
  int seen = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator();
       ++it) {
    if (seen++ == 0) continue;  // discovery and the first pings
    p50.push_back(std::stod((*it)[4]));
    p99.push_back(std::stod((*it)[6]));
    worst = std::max(worst, std::stod((*it)[7]));
    r.roundtrips += std::stol((*it)[8]);
  }
  r.windows = static_cast<int>(p50.size());
  if (r.windows == 0) {
    r.error = "no ddsperf latency reports (see " +
              (dir / ("ddsperf-ping-" + tag + ".log")).string() + ")";
    return r;
  }
  r.ok = true;
  r.p50_us = Median(p50);
  r.p99_us = Median(p99);
  r.max_us = worst;
  return r;
}

// ---------------------------------------------------------------------------------------------
// TrackerCore in process on the same frame sets: compute time per frame set.

struct ComputeResult {
  Stats poll_us;             // Poll (grouping done, solve: mirror angles, triangulation, bodies)
  Stats frame_set_us;        // AddMirrorSamples + AddFrame for both units + Poll
  double cpu_mean_us = NAN;  // thread CPU time of the latter, mean
  std::size_t instants = 0;
  double markers_per_instant = 0.0;
  double max_error_mm = 0.0;
  double valid_bodies_per_instant = 0.0;
};

tracker::TrackerOptions CoreOptions(std::int64_t period_ns) {
  tracker::TrackerOptions o;
  o.grouping_tolerance_ns = static_cast<std::int64_t>(GroupingToleranceMs(period_ns) * 1e6);
  return o;
}

ComputeResult TimeCore(const Scene& scene,
                       const std::vector<FrameSet>& sets,
                       std::int64_t period_ns) {
  tracker::TrackerCore core(CoreOptions(period_ns), scene.bodies);
  for (const SyntheticUnit& u : scene.units) core.SetCalibration(u.unit_id, u.model, 1);
  std::vector<double> poll, total;
  double cpu = 0.0;
  std::size_t markers = 0, bodies = 0;
  ComputeResult r;
  for (const FrameSet& set : sets) {
    const auto a = std::chrono::steady_clock::now();
    const double cpu_a = CpuNowNs();
    for (std::size_t u = 0; u < scene.units.size(); ++u)
      core.AddMirrorSamples(scene.units[u].unit_id, set.encoder[u]);
    for (const tracker::FrameInput& f : set.frames) core.AddFrame(f);
    const auto b = std::chrono::steady_clock::now();
    const std::vector<tracker::Solution> out = core.Poll(set.tick_ns);
    const auto c = std::chrono::steady_clock::now();
    cpu += CpuNowNs() - cpu_a;
    poll.push_back(std::chrono::duration<double, std::micro>(c - b).count());
    total.push_back(std::chrono::duration<double, std::micro>(c - a).count());
    for (const tracker::Solution& s : out) {
      ++r.instants;
      markers += s.markers.size();
      for (const tracker::MarkerSolution& m : s.markers)
        r.max_error_mm = std::max(
            r.max_error_mm,
            1e3 * (m.position_m - scene.points[static_cast<std::size_t>(m.marker_id)]).norm());
      for (const tracker::BodySolution& body : s.bodies) bodies += body.valid ? 1 : 0;
    }
  }
  r.poll_us = Summarise(poll);
  r.frame_set_us = Summarise(total);
  r.cpu_mean_us = sets.empty() ? NAN : cpu / 1e3 / static_cast<double>(sets.size());
  if (r.instants > 0) {
    r.markers_per_instant = static_cast<double>(markers) / static_cast<double>(r.instants);
    r.valid_bodies_per_instant = static_cast<double>(bodies) / static_cast<double>(r.instants);
  }
  return r;
}

void Usage(const char* argv0) {
  std::printf(
      "usage: %s [--seconds S] [--warmup S] [--rates 200,1000] [--tracker PATH] [--ddsperf PATH] "
      "[--keep]\n"
      "  end-to-end latency CameraFrame -> Markers3D through lvt-tracker (domains 120-124),\n"
      "  next to ddsperf's one-way latency and TrackerCore's compute time per frame set.\n",
      argv0);
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 4.0;
  double warmup_s = 0.5;
  std::vector<double> rates = {200.0, 1000.0};
  std::string tracker_exe = (SelfDir() / "lvt-tracker").string();
  std::string ddsperf = "/usr/bin/ddsperf";
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        Usage(argv[0]);
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--seconds") {
        seconds = std::stod(value());
      } else if (a == "--warmup") {
        warmup_s = std::stod(value());
      } else if (a == "--rates") {
        rates.clear();
        std::stringstream ss(value());
        for (std::string r; std::getline(ss, r, ',');) rates.push_back(std::stod(r));
      } else if (a == "--tracker") {
        tracker_exe = value();
      } else if (a == "--ddsperf") {
        ddsperf = value();
      } else if (a == "--keep") {
        keep = true;
      } else {
        Usage(argv[0]);
        return a == "--help" || a == "-h" ? 0 : 2;
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "bad value for %s\n", a.c_str());
      return 2;
    }
  }
  if (!(seconds > 0.0 && seconds <= 30.0) || !(warmup_s >= 0.0 && warmup_s < seconds) ||
      rates.empty() || rates.size() > 2) {
    std::fprintf(stderr, "--seconds in (0, 30], --warmup in [0, seconds), one or two rates\n");
    return 2;
  }
  for (double r : rates) {
    if (!(r >= 10.0 && r <= 1000.0)) {
      std::fprintf(stderr, "a rate must be in [10, 1000] Hz (32 LED slots in a frame)\n");
      return 2;
    }
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGHUP, OnSignal);
  // The children (lvt-tracker, ddsperf) inherit the profile: loopback unless the caller chose.
  setenv("CYCLONEDDS_URI", dds::LoopbackProfileUri().c_str(), 0);
  std::printf("bench_live_latency: CYCLONEDDS_URI=%s\n  tracker %s\n  load average %s\n",
              std::getenv("CYCLONEDDS_URI"),
              tracker_exe.c_str(),
              LoadAverage().c_str());

  ScratchDir dir;
  dir.keep = keep;
  const Scene scene = MakeScene(tracker::testing::TwoUnits(0.0), kBodies);
  if (const std::string e = WriteCalibrationFiles(scene, dir.path()); !e.empty()) {
    std::fprintf(stderr, "cannot write the calibration files: %s\n", e.c_str());
    return 1;
  }

  struct Row {
    double rate_hz;
    std::int64_t period_ns;
    LiveResult live;
    DdsperfResult ddsperf;
    ComputeResult compute;
  };
  std::vector<Row> rows;
  int failures = 0;
  for (std::size_t i = 0; i < rates.size(); ++i) {
    Row row;
    row.rate_hz = rates[i];
    row.period_ns = static_cast<std::int64_t>(std::llround(1e9 / rates[i]));
    const int count = static_cast<int>(std::llround(seconds * rates[i]));
    const auto warmup = static_cast<std::size_t>(std::llround(warmup_s * rates[i]));
    const std::vector<FrameSet> sets = MakeFrameSets(scene, row.period_ns, count);
    // CameraFrame with 32 markers is ~1.8 KB of CDR (56 B per marker + header): ddsperf pings
    // of that size at the same rate.
    const int frame_bytes = 48 + 56 * kMarkers;
    std::printf("\n%.0f Hz: ddsperf ping/pong (domain %d, %d B)...\n",
                rates[i],
                121 + 2 * static_cast<int>(i),
                frame_bytes);
    std::fflush(stdout);
    row.ddsperf = RunDdsperf(ddsperf,
                             121 + 2 * static_cast<int>(i),
                             rates[i],
                             frame_bytes,
                             static_cast<int>(std::ceil(seconds)),
                             dir.path());
    if (!row.ddsperf.ok) {
      std::printf("  ddsperf: %s\n", row.ddsperf.error.c_str());
      ++failures;
    }
    std::printf("%.0f Hz: lvt-tracker live, %d frame sets (domain %d)...\n",
                rates[i],
                count,
                120 + 2 * static_cast<int>(i));
    std::fflush(stdout);
    row.live = RunLive(scene,
                       sets,
                       rates[i],
                       row.period_ns,
                       120 + 2 * static_cast<int>(i),
                       warmup,
                       tracker_exe,
                       dir.path());
    if (!row.live.ok) {
      std::printf("  live: %s\n", row.live.error.c_str());
      ++failures;
    }
    std::printf("  tracker: %s\n  tracker: %s\n  tracker metrics:%s\n",
                row.live.tracker_summary.c_str(),
                row.live.tracker_stopped.c_str(),
                row.live.tracker_metrics.c_str());
    std::printf("%.0f Hz: TrackerCore in process on the same frame sets...\n", rates[i]);
    std::fflush(stdout);
    row.compute = TimeCore(scene, sets, row.period_ns);
    rows.push_back(std::move(row));
  }

  // Reference: ddsperf back-to-back at the same size (the STACK-NOTES figure).
  std::printf("\nddsperf back-to-back ping/pong (domain 124)...\n");
  std::fflush(stdout);
  const DdsperfResult b2b = RunDdsperf(
      ddsperf, 124, 0.0, 48 + 56 * kMarkers, static_cast<int>(std::ceil(seconds)), dir.path());
  if (!b2b.ok) {
    std::printf("  ddsperf: %s\n", b2b.error.c_str());
    ++failures;
  }

  std::printf(
      "\nEnd-to-end: last CameraFrame write -> Markers3D taken (lab clock), 2 units x %d markers, "
      "%d bodies; %.1f s per rate, first %.1f s skipped\n",
      kMarkers,
      kBodies,
      seconds,
      warmup_s);
  std::printf(
      "| rate | instants | received | complete | p50 us | p90 us | p99 us | max us |"
      " ddsperf one-way p50 / p99 us | p50 / one-way | p99 / one-way p99 |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (const Row& r : rows) {
    const Stats& l = r.live.latency_us;
    std::printf(
        "| %.0f Hz | %zu | %zu | %zu | %.0f | %.0f | %.0f | %.0f | %.1f / %.1f | %.1f | %.1f |\n",
        r.rate_hz,
        r.live.published,
        r.live.received,
        r.live.complete,
        l.p50,
        l.p90,
        l.p99,
        l.max,
        r.ddsperf.p50_us,
        r.ddsperf.p99_us,
        l.p50 / r.ddsperf.p50_us,
        l.p99 / r.ddsperf.p99_us);
  }
  std::printf(
      "\nThe same, split at Markers3D.t_published_ns: in the tracker (last CameraFrame write -> "
      "Markers3D written) and the delivery back (written -> taken)\n");
  std::printf(
      "| rate | tracker p50 us | tracker p99 us | delivery p50 us | delivery p99 us |"
      " delivery p50 / one-way p50 |\n");
  std::printf("| --- | --- | --- | --- | --- | --- |\n");
  for (const Row& r : rows) {
    std::printf("| %.0f Hz | %.0f | %.0f | %.0f | %.0f | %.1f |\n",
                r.rate_hz,
                r.live.in_tracker_us.p50,
                r.live.in_tracker_us.p99,
                r.live.delivery_us.p50,
                r.live.delivery_us.p99,
                r.live.delivery_us.p50 / r.ddsperf.p50_us);
  }
  std::printf(
      "ddsperf one-way at the frame rate (ping at that rate, %d B); back-to-back: p50 %.1f us, "
      "p99 %.1f us (%ld round trips)\n",
      48 + 56 * kMarkers,
      b2b.p50_us,
      b2b.p99_us,
      b2b.roundtrips);
  std::printf("\nTrackerCore compute per frame set (same frames, in process)\n");
  std::printf(
      "| rate | frame sets | Poll p50 us | Poll p99 us | add+Poll p50 us | add+Poll p99 us |"
      " CPU mean us | p50 / period | markers | bodies valid | max error mm |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (const Row& r : rows) {
    const ComputeResult& c = r.compute;
    std::printf(
        "| %.0f Hz | %zu | %.0f | %.0f | %.0f | %.0f | %.0f | %.3f | %.1f | %.1f | %.2f |\n",
        r.rate_hz,
        c.frame_set_us.n,
        c.poll_us.p50,
        c.poll_us.p99,
        c.frame_set_us.p50,
        c.frame_set_us.p99,
        c.cpu_mean_us,
        c.frame_set_us.p50 * 1e3 / static_cast<double>(r.period_ns),
        c.markers_per_instant,
        c.valid_bodies_per_instant,
        c.max_error_mm);
  }
  std::printf("\nPublisher: last CameraFrame write p50/p99 us");
  for (const Row& r : rows)
    std::printf("  %.0f Hz: %.0f / %.0f (late ticks %zu)",
                r.rate_hz,
                r.live.write_us.p50,
                r.live.write_us.p99,
                r.live.late_ticks);
  std::printf("\nload average %s%s\n",
              LoadAverage().c_str(),
              keep ? ("; logs kept in " + dir.path().string()).c_str() : "");
  return failures == 0 ? 0 : 1;
}
