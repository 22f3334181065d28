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
#include "synthetic.h"
#include "tracker_core.h"

namespace {

using namespace lvt;
using namespace std::chrono_literals;
using test::ReadText;
using tracker::testing::SyntheticUnit;

constexpr int kBodies = 8;
constexpr int kMarkersPerBody = 4;
constexpr int kMarkers = kBodies * kMarkersPerBody;   // per unit view: 2 units x 32 markers
constexpr std::int64_t kEncoderPeriodNs = 1'000'000;  // 1 kHz encoder, as the lab configs
constexpr double kPrincipalDistanceSu = 7600.0;
// The mirrors sway (a sine of this amplitude and frequency) so that every marker's ray needs
// the mirror angle at its own LED pulse, as when tracking (docs/tracker.md step 3).
constexpr double kSwayAmplitudeRad = 0.01;
constexpr double kSwayHz = 1.0;
// The first MirrorState carries this much encoder history (under MAX_ENCODER_SAMPLES = 64).
constexpr std::int64_t kFirstHistoryNs = 20'000'000;

std::int64_t Now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double CpuNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

void SleepUntil(std::int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

struct Stats {
  std::size_t n = 0;
  double p50 = NAN, p90 = NAN, p99 = NAN, max = NAN, mean = NAN;
};

// Nearest-rank percentiles.
Stats Summarise(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  s.p50 = at(0.5);
  s.p90 = at(0.9);
  s.p99 = at(0.99);
  s.max = v.back();
  double sum = 0.0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  return s;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// PIDs of the children alive, so that an interrupted run (Ctrl-C, SIGTERM from a timeout)
// still ends them: the handler kills exactly these, by PID, then exits.
constexpr int kMaxChildren = 8;
std::atomic<pid_t> g_children[kMaxChildren];

void Register(pid_t pid, bool add) {
  for (std::atomic<pid_t>& slot : g_children) {
    pid_t expected = add ? 0 : pid;
    if (slot.compare_exchange_strong(expected, add ? pid : 0)) return;
  }
}

extern "C" void OnSignal(int signal) {
  for (std::atomic<pid_t>& slot : g_children) {
    const pid_t pid = slot.load();
    if (pid > 0) kill(pid, SIGKILL);
  }
  _exit(128 + signal);
}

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
  static lvt::runtime::SubprocessOptions LogFile(const std::filesystem::path& log) {
    lvt::runtime::SubprocessOptions options;
    options.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
    options.output_file = log;
    options.truncate_output_file = true;
    return options;
  }
  lvt::runtime::Subprocess child_;
};

// A scratch folder, removed at the end unless --keep.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "lvt-bench-live-XXXXXX").string();
    path_ = mkdtemp(pattern.data());
  }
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

// ---------------------------------------------------------------------------------------------
// The scene: two units 3 m apart (synthetic.h), 8 bodies of 4 markers placed in the volume
// they both see, mirrors swaying about their aim.

struct Scene {
  std::vector<SyntheticUnit> units;
  std::vector<tracker::BodyDefinition> bodies;
  std::vector<Eigen::Vector3d> points;  // by marker id 0..31, global, m

  double Angle(std::size_t unit, std::int64_t t_ns) const {
    return units[unit].mirror.angle0_rad +
           kSwayAmplitudeRad *
               std::sin(2.0 * std::numbers::pi * kSwayHz * 1e-9 * static_cast<double>(t_ns));
  }
};

Scene MakeScene() {
  Scene s;
  s.units = tracker::testing::TwoUnits(0.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> offset(-0.08, 0.08);
  const std::vector<Eigen::Vector3d> centres = tracker::testing::CloudPoints(kBodies, 5);
  s.points.resize(kMarkers);
  for (int b = 0; b < kBodies; ++b) {
    tracker::BodyDefinition body;
    body.name = "body" + std::to_string(b);
    for (int k = 0; k < kMarkersPerBody; ++k) {
      const int id = b * kMarkersPerBody + k;
      body.marker_ids.push_back(id);
      body.markers_m.emplace_back(offset(rng), offset(rng), offset(rng));
      // Each body at its centre, unrotated: its body frame is the global frame shifted.
      s.points[static_cast<std::size_t>(id)] =
          centres[static_cast<std::size_t>(b)] + body.markers_m.back();
    }
    s.bodies.push_back(body);
  }
  return s;
}

// One instant: both units' frames and the encoder samples each mirror controller sends with it
// (times relative to the run's start; the run adds its base time).
struct FrameSet {
  std::int64_t start_ns = 0;
  std::int64_t mid_ns = 0;                  // Markers3D.t_ns (mean mid-exposure of equal frames)
  std::int64_t tick_ns = 0;                 // when it is published: the end of the frame period
  std::vector<tracker::FrameInput> frames;  // per unit
  std::vector<std::vector<std::pair<std::int64_t, double>>> encoder;  // per unit
};

// SELSPOT pulses the LEDs one after another in ~100 us slots (docs/tracker.md step 3); at
// 1000 Hz 32 slots of 100 us do not fit a 1 ms period, so the slot shrinks to fit 96% of it.
std::int64_t PulseNs(std::int64_t period_ns) {
  return std::min<std::int64_t>(100'000, (period_ns * 96 / 100) / kMarkers);
}

std::vector<FrameSet> MakeFrameSets(const Scene& scene, std::int64_t period_ns, int count) {
  const std::int64_t pulse = PulseNs(period_ns);
  std::vector<FrameSet> sets;
  sets.reserve(static_cast<std::size_t>(count));
  std::mt19937 noise(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<std::int64_t> encoder_done(scene.units.size(), -kFirstHistoryNs);
  for (int k = 0; k < count; ++k) {
    FrameSet set;
    set.start_ns = static_cast<std::int64_t>(k) * period_ns;
    const std::int64_t end = set.start_ns + kMarkers * pulse;
    set.mid_ns = set.start_ns + (end - set.start_ns) / 2;
    set.tick_ns = set.start_ns + period_ns;
    for (std::size_t u = 0; u < scene.units.size(); ++u) {
      tracker::FrameInput f;
      f.unit_id = scene.units[u].unit_id;
      f.frame_seq = static_cast<std::uint64_t>(k) + 1;
      f.t_exposure_start_ns = set.start_ns;
      f.t_exposure_end_ns = end;
      f.principal_distance_su = kPrincipalDistanceSu;
      for (int i = 0; i < kMarkers; ++i) {
        tracker::MarkerObservation m;
        m.marker_id = i;
        m.t_sample_ns = set.start_ns + i * pulse + pulse / 2;
        const auto n = photogrammetry::ProjectNormalizedChecked(
            calibration::VirtualCamera(scene.units[u].model, scene.Angle(u, m.t_sample_ns)),
            scene.points[static_cast<std::size_t>(i)]);
        if (!n) continue;
        // Thesis-level image noise (~1 SU at d = 7600 SU), so the solver does real work.
        m.normalized = *n + 1.3e-4 * Eigen::Vector2d(gauss(noise), gauss(noise));
        m.usable = true;
        m.intensity = 15;
        f.markers.push_back(m);
      }
      set.frames.push_back(std::move(f));
      // Encoder samples on the 1 kHz grid since the previous state, up to the publication
      // tick: that covers the frame's last pulse, so the tracker need not wait for the mirror.
      std::vector<std::pair<std::int64_t, double>> samples;
      std::int64_t t = (encoder_done[u] / kEncoderPeriodNs + 1) * kEncoderPeriodNs;
      for (; t <= set.tick_ns; t += kEncoderPeriodNs) samples.emplace_back(t, scene.Angle(u, t));
      if (!samples.empty()) encoder_done[u] = samples.back().first;
      set.encoder.push_back(std::move(samples));
    }
    sets.push_back(std::move(set));
  }
  return sets;
}

// ---------------------------------------------------------------------------------------------
// Files for the tracker.

io::LvtUnitCalibrationFile CalibrationFile(const SyntheticUnit& u) {
  io::LvtUnitCalibrationFile f;
  f.unit_id = u.unit_id;
  f.model = u.model;
  f.verdict = "good";
  f.principal_distance_su = kPrincipalDistanceSu;
  f.num_observations = 100;
  return f;
}

std::string Vec(const Eigen::Vector3d& v) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "[%.9f, %.9f, %.9f]", v.x(), v.y(), v.z());
  return buffer;
}

double GroupingToleranceMs(std::int64_t period_ns) {
  // Under half a period, so consecutive frames of one camera never merge (docs/tracker.md).
  return std::min(2.0, 0.4 * static_cast<double>(period_ns) * 1e-6);
}

std::string LabToml(const Scene& scene, int domain, double rate_hz, std::int64_t period_ns) {
  std::string t =
      "[lab]\nname = \"bench-live-latency\"\ndds_domain = " + std::to_string(domain) + "\n";
  for (const SyntheticUnit& u : scene.units) {
    const std::string id = std::to_string(u.unit_id);
    t += "\n[[unit]]\nid = " + id + "\ncamera = \"selspot-" + id +
         "\"\nframe_rate_hz = " + std::to_string(rate_hz) +
         "\nencoder_rate_hz = 1000.0\nlvt_calibration = \"unit" + id + "-lvt.json\"\n" +
         R"([unit.mirror_drive]
max_speed_rad_s = 12.566
max_accel_rad_s2 = 25.0
soft_limit_min_rad = -3.1
soft_limit_max_rad = 3.1
encoder_counts_per_rev = 655360
)";
  }
  for (const tracker::BodyDefinition& b : scene.bodies) {
    t += "\n[[body]]\nname = \"" + b.name + "\"\nmarker_ids = [";
    for (std::size_t i = 0; i < b.marker_ids.size(); ++i)
      t += (i ? ", " : "") + std::to_string(b.marker_ids[i]);
    t += "]\nmarkers_m = [";
    for (std::size_t i = 0; i < b.markers_m.size(); ++i) t += (i ? ", " : "") + Vec(b.markers_m[i]);
    t += "]\n";
  }
  char tracker[160];
  std::snprintf(tracker,
                sizeof tracker,
                "\n[services.tracker]\ngrouping_tolerance_ms = %.3f\nsummary_period_s = 1.0\n",
                GroupingToleranceMs(period_ns));
  return t + tracker;
}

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

// ---------------------------------------------------------------------------------------------
// The live run against lvt-tracker.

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
  std::size_t complete = 0;     // ... with all 32 markers and both units, none stale
  std::size_t late_ticks = 0;   // publication started more than half a period late
  std::string tracker_summary;  // the tracker's own last summary line (exposure -> publish)
  std::string tracker_stopped;
  std::string tracker_metrics;  // bad input by reason and stale events, scraped before the stop
};

struct Received {
  std::int64_t t_ns = 0;
  std::int64_t rx_ns = 0;
  std::int64_t published_ns = 0;  // Markers3D.t_published_ns
  std::size_t markers = 0;
  std::size_t used = 0;
  std::size_t stale = 0;
};

std::vector<lvt_CameraMarker> WireMarkers(const tracker::FrameInput& f, std::int64_t base_ns) {
  std::vector<lvt_CameraMarker> out;
  for (const tracker::MarkerObservation& m : f.markers) {
    lvt_CameraMarker c{};
    c.marker_id = static_cast<std::uint16_t>(m.marker_id);
    c.status = lvt_MARKER_OK;
    c.intensity = static_cast<std::uint8_t>(m.intensity);
    c.u_normalized = m.normalized.x();
    c.v_normalized = m.normalized.y();
    c.u_corrected_su = m.normalized.x() * kPrincipalDistanceSu;
    c.v_corrected_su = m.normalized.y() * kPrincipalDistanceSu;
    c.t_sample_ns = m.t_sample_ns + base_ns;
    out.push_back(c);
  }
  return out;
}

LiveResult RunLive(const Scene& scene,
                   const std::vector<FrameSet>& sets,
                   double rate_hz,
                   std::int64_t period_ns,
                   int domain,
                   std::size_t warmup_sets,
                   const std::string& tracker_exe,
                   const std::filesystem::path& dir) {
  LiveResult r;
  const std::string tag = std::to_string(static_cast<int>(rate_hz));
  const std::filesystem::path lab = dir / ("lab-" + tag + ".toml");
  std::ofstream(lab) << LabToml(scene, domain, rate_hz, period_ns);

  dds::Participant participant(domain);
  dds::Topic<lvt_CameraFrame> frame_topic(participant);
  dds::Topic<lvt_MirrorState> mirror_topic(participant);
  dds::Topic<lvt_Markers3D> markers_topic(participant);
  // The gateway's offer: a deadline of 1.5 frame periods per unit (docs/tracker.md).
  dds::Writer<lvt_CameraFrame> frame_writer(
      participant, frame_topic, dds::QosOptions{.rate_hz = rate_hz});
  dds::Writer<lvt_MirrorState> mirror_writer(participant, mirror_topic);
  dds::QosOptions reader_qos;
  reader_qos.history_depth = 256;  // the receiver takes at once; depth only guards a stall
  dds::Reader<lvt_Markers3D> markers_reader(participant, markers_topic, reader_qos);

  Process tracker({tracker_exe, "--config", lab.string(), "--domain", std::to_string(domain)},
                  dir / ("tracker-" + tag + ".log"));
  if (!tracker.started()) {
    r.error = "cannot start " + tracker_exe;
    return r;
  }
  if (!tracker.WaitForOutput(std::regex("calibration version 1 from"), 2, 30s)) {
    r.error = "lvt-tracker did not load both calibrations:\n" + tracker.output();
    return r;
  }
  if (!markers_reader.WaitForWriters(1, 20s).ok() || !frame_writer.WaitForReaders(1, 20s).ok() ||
      !mirror_writer.WaitForReaders(1, 20s).ok()) {
    r.error = "lvt-tracker's endpoints did not match:\n" + tracker.output();
    return r;
  }
  std::this_thread::sleep_for(500ms);  // the remote side's matching completes too

  // Times on the wire: the frame sets' relative times plus a base on the 1 ms encoder grid a
  // little in the future; the samples are laid out before the clock starts.
  const std::int64_t base = ((Now() + 300'000'000) / kEncoderPeriodNs + 1) * kEncoderPeriodNs;
  std::vector<std::vector<std::vector<lvt_CameraMarker>>> wire(sets.size());
  std::vector<std::vector<std::vector<lvt_MirrorAngleSample>>> encoder(sets.size());
  for (std::size_t k = 0; k < sets.size(); ++k) {
    for (std::size_t u = 0; u < scene.units.size(); ++u) {
      wire[k].push_back(WireMarkers(sets[k].frames[u], base));
      std::vector<lvt_MirrorAngleSample> samples;
      for (const auto& [t, a] : sets[k].encoder[u]) samples.push_back({t + base, a});
      encoder[k].push_back(std::move(samples));
    }
  }

  std::atomic<bool> stop{false};
  std::vector<Received> received;
  received.reserve(sets.size() + 64);
  std::thread receiver([&] {
    while (!stop.load()) {
      if (!markers_reader.WaitForData(20ms)) continue;
      const std::int64_t rx = Now();
      for (const auto& s : markers_reader.Take(256)) {
        if (!s.valid()) continue;
        received.push_back({s.data.t_ns,
                            rx,
                            s.data.t_published_ns,
                            dds::ViewSequence(s.data.markers).size(),
                            dds::ViewSequence(s.data.units_used).size(),
                            dds::ViewSequence(s.data.units_stale).size()});
      }
    }
  });

  std::vector<std::int64_t> published_at(sets.size(), 0);
  std::vector<double> write_us;
  std::uint64_t mirror_seq = 0;
  bool write_failed = false;
  for (std::size_t k = 0; k < sets.size() && !write_failed; ++k) {
    const FrameSet& set = sets[k];
    const std::int64_t tick = base + set.tick_ns;
    SleepUntil(tick);
    if (Now() > tick + period_ns / 2 && k >= warmup_sets) ++r.late_ticks;
    // The mirror controllers' states first: the frames' last pulses are then covered and the
    // instant is complete when the last frame arrives (docs/tracker.md step 2).
    for (std::size_t u = 0; u < scene.units.size(); ++u) {
      std::vector<lvt_MirrorAngleSample>& samples = encoder[k][u];
      if (samples.empty()) continue;
      lvt_MirrorState state{};
      state.unit_id = scene.units[u].unit_id;
      state.seq = ++mirror_seq;
      state.t_ns = samples.back().t_ns;
      state.encoder_angle_rad = samples.back().encoder_angle_rad;
      state.mode = lvt_MIRROR_TRACK;
      dds::BorrowSequence(state.samples, std::span<lvt_MirrorAngleSample>(samples));
      write_failed |= !mirror_writer.Write(state).ok();
    }
    for (std::size_t u = 0; u < scene.units.size(); ++u) {
      const tracker::FrameInput& f = set.frames[u];
      lvt_CameraFrame frame{};
      frame.unit_id = f.unit_id;
      frame.frame_seq = f.frame_seq;
      frame.t_exposure_start_ns = f.t_exposure_start_ns + base;
      frame.t_exposure_end_ns = f.t_exposure_end_ns + base;
      frame.principal_distance_su = kPrincipalDistanceSu;
      dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(wire[k][u]));
      const std::int64_t before = Now();
      write_failed |= !frame_writer.Write(frame).ok();
      if (u + 1 == scene.units.size()) {
        published_at[k] = before;
        if (k >= warmup_sets) write_us.push_back(1e-3 * static_cast<double>(Now() - before));
      }
    }
  }
  std::this_thread::sleep_for(300ms);  // the last solutions (well under max_wait_ms + margin)
  stop.store(true);
  receiver.join();
  if (write_failed) r.error = "a DDS write failed";

  // The tracker's own counters, from its Prometheus endpoint, before it stops.
  {
    const std::string text = tracker.output();
    static const std::regex url(R"(metrics http://127\.0\.0\.1:(\d+)/metrics)");
    static const std::regex series(
        R"((lvt_tracker_bad_input_total\{reason="[^"]+"\}|lvt_tracker_unit_stale_events_total\{unit="[^"]+"\}) ([0-9.e+]+))");
    std::smatch m;
    bool scraped = false;
    if (std::regex_search(text, m, url)) {
      if (const auto scrape = test::HttpGet(std::stoi(m[1]), "/metrics")) {
        scraped = true;
        for (auto it = std::sregex_iterator(scrape->begin(), scrape->end(), series);
             it != std::sregex_iterator();
             ++it)
          if (std::stod((*it)[2]) != 0.0)
            r.tracker_metrics += " " + (*it)[1].str() + " " + (*it)[2].str();
      }
    }
    if (!scraped)
      r.tracker_metrics = " (not scraped: no metrics address in the log or no answer)";
    else if (r.tracker_metrics.empty())
      r.tracker_metrics = " (no bad input, no stale events)";
  }
  tracker.Stop(SIGTERM, 10s);
  const std::string log = tracker.output();
  static const std::regex summary(R"([^\n]*instants published, latency p50[^\n]*)");
  for (auto it = std::sregex_iterator(log.begin(), log.end(), summary);
       it != std::sregex_iterator();
       ++it)
    r.tracker_summary = it->str();
  std::smatch stopped;
  static const std::regex stopped_line(R"(stopped: [^\n]*)");
  if (std::regex_search(log, stopped, stopped_line)) r.tracker_stopped = stopped.str();

  std::vector<double> latency, in_tracker, delivery;
  std::vector<bool> seen(sets.size(), false);
  for (const Received& m : received) {
    const std::int64_t rel = m.t_ns - base - sets.front().mid_ns;
    const auto k = static_cast<long long>(
        std::llround(static_cast<double>(rel) / static_cast<double>(period_ns)));
    if (k < 0 || static_cast<std::size_t>(k) >= sets.size()) continue;
    const auto i = static_cast<std::size_t>(k);
    if (std::llabs(m.t_ns - base - sets[i].mid_ns) > 1000 || seen[i] || published_at[i] == 0)
      continue;
    seen[i] = true;
    if (i < warmup_sets) continue;
    ++r.received;
    if (m.markers == static_cast<std::size_t>(kMarkers) && m.used == scene.units.size() &&
        m.stale == 0)
      ++r.complete;
    latency.push_back(1e-3 * static_cast<double>(m.rx_ns - published_at[i]));
    in_tracker.push_back(1e-3 * static_cast<double>(m.published_ns - published_at[i]));
    delivery.push_back(1e-3 * static_cast<double>(m.rx_ns - m.published_ns));
  }
  r.published = sets.size() > warmup_sets ? sets.size() - warmup_sets : 0;
  r.latency_us = Summarise(latency);
  r.in_tracker_us = Summarise(in_tracker);
  r.delivery_us = Summarise(delivery);
  r.write_us = Summarise(write_us);
  r.ok = r.error.empty() && r.received > 0;
  if (r.received == 0 && r.error.empty()) r.error = "no Markers3D received:\n" + log;
  return r;
}

std::string LoadAverage() {
  std::string s = ReadText("/proc/loadavg");
  if (const auto n = s.find(' ', s.find(' ', s.find(' ') + 1) + 1); n != std::string::npos)
    s.resize(n);
  return s;
}

std::filesystem::path SelfDir() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::current_path() : self.parent_path();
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
  const Scene scene = MakeScene();
  for (const SyntheticUnit& u : scene.units) {
    const io::IoStatus s = io::WriteLvtUnitCalibration(
        CalibrationFile(u), dir.path() / ("unit" + std::to_string(u.unit_id) + "-lvt.json"));
    if (!s.ok) {
      std::fprintf(stderr, "cannot write the calibration files: %s\n", s.message.c_str());
      return 1;
    }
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
