#include "live_harness.h"

#include <fcntl.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <span>
#include <sstream>

#include "../runtime/process_util.h"
#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"

namespace lvt::bench {
namespace {

// PIDs of the children alive (Register, OnSignal).
constexpr int kMaxChildren = 8;
std::atomic<pid_t> g_children[kMaxChildren];

}  // namespace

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

Scene MakeScene(std::vector<SyntheticUnit> units, int bodies) {
  Scene s;
  s.units = std::move(units);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> offset(-0.08, 0.08);
  const std::vector<Eigen::Vector3d> centres = tracker::testing::CloudPoints(bodies, 5);
  s.points.resize(static_cast<std::size_t>(bodies * kMarkersPerBody));
  for (int b = 0; b < bodies; ++b) {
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

std::int64_t PulseNs(std::int64_t period_ns, std::size_t markers) {
  return std::min<std::int64_t>(100'000,
                                (period_ns * 96 / 100) / static_cast<std::int64_t>(markers));
}

std::vector<FrameSet> MakeFrameSets(const Scene& scene, std::int64_t period_ns, int count) {
  const std::size_t markers = scene.markers();
  const std::int64_t pulse = PulseNs(period_ns, markers);
  std::vector<FrameSet> sets;
  sets.reserve(static_cast<std::size_t>(count));
  std::mt19937 noise(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<std::int64_t> encoder_done(scene.units.size(), -kFirstHistoryNs);
  for (int k = 0; k < count; ++k) {
    FrameSet set;
    set.start_ns = static_cast<std::int64_t>(k) * period_ns;
    const std::int64_t end = set.start_ns + static_cast<std::int64_t>(markers) * pulse;
    set.mid_ns = set.start_ns + (end - set.start_ns) / 2;
    set.tick_ns = set.start_ns + period_ns;
    for (std::size_t u = 0; u < scene.units.size(); ++u) {
      tracker::FrameInput f;
      f.unit_id = scene.units[u].unit_id;
      f.frame_seq = static_cast<std::uint64_t>(k) + 1;
      f.t_exposure_start_ns = set.start_ns;
      f.t_exposure_end_ns = end;
      f.principal_distance_su = kPrincipalDistanceSu;
      for (int i = 0; i < static_cast<int>(markers); ++i) {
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

std::string WriteCalibrationFiles(const Scene& scene, const std::filesystem::path& dir) {
  for (const SyntheticUnit& u : scene.units) {
    const io::IoStatus s = io::WriteLvtUnitCalibration(
        CalibrationFile(u), dir / ("unit" + std::to_string(u.unit_id) + "-lvt.json"));
    if (!s.ok) return s.message;
  }
  return {};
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
// The live run against lvt-tracker.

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
  if (!tracker.WaitForOutput(
          std::regex("calibration version 1 from"), static_cast<int>(scene.units.size()), 30s)) {
    r.error = "lvt-tracker did not load every unit's calibration:\n" + tracker.output();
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
  double cpu_start = 0.0;
  std::int64_t measured_start = 0;
  std::vector<double> write_us;
  std::uint64_t mirror_seq = 0;
  bool write_failed = false;
  for (std::size_t k = 0; k < sets.size() && !write_failed; ++k) {
    const FrameSet& set = sets[k];
    const std::int64_t tick = base + set.tick_ns;
    SleepUntil(tick);
    if (k == warmup_sets) {
      cpu_start = test::ProcessCpuSeconds(tracker.pid()).value_or(0.0);
      measured_start = Now();
    }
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
  if (measured_start > 0) {
    r.tracker_cpu_s = test::ProcessCpuSeconds(tracker.pid()).value_or(0.0) - cpu_start;
    r.measured_s = 1e-9 * static_cast<double>(Now() - measured_start);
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
    if (m.markers == scene.markers() && m.used == scene.units.size() && m.stale == 0) ++r.complete;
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

std::string LoadAverage() { return test::LoadAverages(); }

std::filesystem::path SelfDir() { return runtime::SelfExecutable().parent_path(); }

}  // namespace lvt::bench
