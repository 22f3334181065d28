// The live-tracker harness of the end-to-end benchmarks (bench_live_latency, bench_live_scale):
// a synthetic scene of units and rigid bodies with a known geometry (tests/tracker/synthetic.h),
// its frame sets as the camera gateways and mirror controllers would publish them, the
// tracker's lab config and calibration files, and the live run: lvt-tracker as a child
// process, the gateways' and controllers' writes played from this process at the frame rate,
// Markers3D taken back and timed on the lab clock. Not a test: nothing here judges a figure.
#pragma once

#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "../runtime/process_util.h"
#include "io/unit_calibration.h"
#include "runtime/subprocess.h"
#include "synthetic.h"
#include "tracker_core.h"

namespace lvt::bench {

using namespace std::chrono_literals;
using tracker::testing::SyntheticUnit;

inline constexpr int kMarkersPerBody = 4;
inline constexpr std::int64_t kEncoderPeriodNs = 1'000'000;  // 1 kHz encoder, as the lab configs
inline constexpr double kPrincipalDistanceSu = 7600.0;
// The mirrors sway (a sine of this amplitude and frequency) so that every marker's ray needs
// the mirror angle at its own LED pulse, as when tracking (docs/tracker.md step 3).
inline constexpr double kSwayAmplitudeRad = 0.01;
inline constexpr double kSwayHz = 1.0;
// The first MirrorState carries this much encoder history (under MAX_ENCODER_SAMPLES = 64).
inline constexpr std::int64_t kFirstHistoryNs = 20'000'000;

// The lab clock (CLOCK_REALTIME, as every service), ns.
std::int64_t Now();
// This thread's CPU time, ns.
double CpuNowNs();
void SleepUntil(std::int64_t t_ns);

struct Stats {
  std::size_t n = 0;
  double p50 = NAN, p90 = NAN, p99 = NAN, max = NAN, mean = NAN;
};
// Nearest-rank percentiles.
Stats Summarise(std::vector<double> v);
double Median(std::vector<double> v);

// The children alive, so that an interrupted run (Ctrl-C, SIGTERM from a timeout) still ends
// them: OnSignal kills exactly these, by PID, then exits. Install it with std::signal.
void Register(pid_t pid, bool add);
extern "C" void OnSignal(int signal);

// A child process whose stdout and stderr go to a log file (not a pipe: a pipe nobody drains
// while the benchmark is busy publishing would block the child and distort its timing),
// registered so that an interrupted run still ends it.
class Process {
 public:
  Process(const std::vector<std::string>& argv, const std::filesystem::path& log)
      : child_(argv, LogFile(log)) {
    if (child_.started()) Register(child_.pid(), true);
  }
  ~Process() { Stop(SIGKILL, 2s); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  bool started() const { return child_.started(); }
  pid_t pid() const { return child_.pid(); }
  std::string output() { return child_.output(); }

  // Exit code once it ended within `timeout`.
  std::optional<int> Wait(std::chrono::milliseconds timeout) {
    const pid_t pid = child_.pid();
    const std::optional<int> code = child_.Wait(timeout);
    if (code && pid > 0) Register(pid, false);
    return code;
  }

  // `signal`, then SIGKILL if it has not ended after `grace`.
  std::optional<int> Stop(int signal, std::chrono::milliseconds grace) {
    if (!child_.running()) return Wait(0ms);
    child_.Signal(signal);
    if (auto code = Wait(grace)) return code;
    child_.Signal(SIGKILL);
    return Wait(5s);
  }

  // Waits until the log matches `pattern` `count` times, the process ends, or the timeout.
  bool WaitForOutput(const std::regex& pattern, int count, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const std::string text = output();
      const auto n = std::distance(std::sregex_iterator(text.begin(), text.end(), pattern),
                                   std::sregex_iterator());
      if (n >= count) return true;
      if (Wait(0ms) || std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(50ms);
    }
  }

 private:
  static runtime::SubprocessOptions LogFile(const std::filesystem::path& log) {
    runtime::SubprocessOptions options;
    options.output = runtime::SubprocessOptions::Output::kAppendToFile;
    options.output_file = log;
    options.truncate_output_file = true;
    return options;
  }
  runtime::Subprocess child_;
};

// A scratch folder, removed at the end unless --keep.
class ScratchDir {
 public:
  ScratchDir() : path_(test::MakeTempFolder("lvt-bench-live")) {}
  ~ScratchDir() {
    if (keep) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  bool keep = false;

 private:
  std::filesystem::path path_;
};

// The scene: units (synthetic.h), bodies of 4 markers placed in the volume every unit sees,
// mirrors swaying about their aim.
struct Scene {
  std::vector<SyntheticUnit> units;
  std::vector<tracker::BodyDefinition> bodies;
  std::vector<Eigen::Vector3d> points;  // by marker id, global, m

  std::size_t markers() const { return points.size(); }
  double Angle(std::size_t unit, std::int64_t t_ns) const {
    return units[unit].mirror.angle0_rad +
           kSwayAmplitudeRad *
               std::sin(2.0 * std::numbers::pi * kSwayHz * 1e-9 * static_cast<double>(t_ns));
  }
};
Scene MakeScene(std::vector<SyntheticUnit> units, int bodies);

// One instant: every unit's frame and the encoder samples each mirror controller sends with it
// (times relative to the run's start; the run adds its base time).
struct FrameSet {
  std::int64_t start_ns = 0;
  std::int64_t mid_ns = 0;                  // Markers3D.t_ns (mean mid-exposure of equal frames)
  std::int64_t tick_ns = 0;                 // when it is published: the end of the frame period
  std::vector<tracker::FrameInput> frames;  // per unit
  std::vector<std::vector<std::pair<std::int64_t, double>>> encoder;  // per unit
};

// SELSPOT pulses the LEDs one after another in ~100 us slots (docs/tracker.md step 3); when
// the markers' slots do not fit the period (32 at 1000 Hz) they shrink to fill 96% of it.
std::int64_t PulseNs(std::int64_t period_ns, std::size_t markers);
std::vector<FrameSet> MakeFrameSets(const Scene& scene, std::int64_t period_ns, int count);

io::LvtUnitCalibrationFile CalibrationFile(const SyntheticUnit& u);
// Every unit's unit<N>-lvt.json in `dir`; the message of the first failure, or empty.
std::string WriteCalibrationFiles(const Scene& scene, const std::filesystem::path& dir);
double GroupingToleranceMs(std::int64_t period_ns);
std::string LabToml(const Scene& scene, int domain, double rate_hz, std::int64_t period_ns);

struct LiveResult {
  bool ok = false;
  std::string error;
  Stats latency_us;  // last CameraFrame write -> Markers3D taken
  Stats write_us;    // the last CameraFrame's dds_write itself
  // latency_us split at Markers3D.t_published_ns: in the tracker (delivery to it, grouping,
  // solving) and the delivery of Markers3D back.
  Stats in_tracker_us;
  Stats delivery_us;
  std::size_t published = 0;    // instants published (after warm-up)
  std::size_t received = 0;     // their Markers3D received
  std::size_t complete = 0;     // ... with every marker and every unit, none stale
  std::size_t late_ticks = 0;   // publication started more than half a period late
  double tracker_cpu_s = 0.0;   // lvt-tracker's utime + stime over the measured sets
  double measured_s = 0.0;      // the lab-clock time those sets took
  std::string tracker_summary;  // the tracker's own last summary line (exposure -> publish)
  std::string tracker_stopped;
  std::string tracker_metrics;  // bad input by reason and stale events, scraped before the stop
};

LiveResult RunLive(const Scene& scene,
                   const std::vector<FrameSet>& sets,
                   double rate_hz,
                   std::int64_t period_ns,
                   int domain,
                   std::size_t warmup_sets,
                   const std::string& tracker_exe,
                   const std::filesystem::path& dir);

std::string LoadAverage();
std::filesystem::path SelfDir();

}  // namespace lvt::bench
