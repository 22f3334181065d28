#include "tracker_service.h"

#include <prometheus/registry.h>

#include <algorithm>
#include <cmath>

#include "dds/sample_util.h"

namespace lvt::tracker {
namespace {

constexpr dds_attach_t kFrameToken = 1;
constexpr dds_attach_t kMirrorToken = 2;
constexpr dds_attach_t kCalibrationToken = 3;
constexpr std::int64_t kLoggedStaleSpellNs = 100'000'000;  // 20 periods at 200 Hz

double MaxFrameRate(const config::LabConfig& lab) {
  double rate = 0.0;
  for (const config::UnitConfig& u : lab.units) rate = std::max(rate, u.frame_rate_hz);
  return rate;
}

double MinFrameRate(const config::LabConfig& lab) {
  double rate = 0.0;
  for (const config::UnitConfig& u : lab.units)
    if (u.frame_rate_hz > 0.0)
      rate = rate == 0.0 ? u.frame_rate_hz : std::min(rate, u.frame_rate_hz);
  return rate;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

TrackerService::TrackerService(runtime::ServiceContext& ctx, TrackerServiceOptions options)
    : ctx_(ctx),
      options_(options),
      core_(options.core, BodiesOf(ctx.lab())),
      frame_topic_(ctx.participant()),
      mirror_topic_(ctx.participant()),
      calibration_topic_(ctx.participant()),
      markers_topic_(ctx.participant()),
      pose_topic_(ctx.participant()),
      calibrations_(TrackerCalibrationFeedSetup(ctx.lab()), ctx.log(), ctx.metrics()) {
  core_.SetReflectionModel(ReflectionModelOf(ctx.lab()));
  prometheus::Registry& registry = ctx.metrics();
  RegisterMetrics(registry);
  AddUnitLinks(registry);
  OpenEntities();
}

void TrackerService::RegisterMetrics(prometheus::Registry& registry) {
  // Exposure (mid-exposure of the instant, lab clock) to the return of the Markers3D write.
  latency_ = &prometheus::BuildHistogram()
                  .Name("lvt_tracker_latency_seconds")
                  .Help("exposure time of an instant to publication of its Markers3D, s")
                  .Register(registry)
                  .Add({},
                       prometheus::Histogram::BucketBoundaries{0.0005,
                                                               0.001,
                                                               0.002,
                                                               0.004,
                                                               0.006,
                                                               0.008,
                                                               0.010,
                                                               0.015,
                                                               0.020,
                                                               0.030,
                                                               0.050,
                                                               0.100,
                                                               0.250});
  skew_ = &prometheus::BuildHistogram()
               .Name("lvt_tracker_skew_normalized")
               .Help("normalised skew-ray error of reconstructed markers (thesis 2.2.2)")
               .Register(registry)
               .Add({},
                    prometheus::Histogram::BucketBoundaries{
                        1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 1.5e-3, 3e-3, 1e-2});
  markers_tracked_ = &prometheus::BuildGauge()
                          .Name("lvt_tracker_markers_tracked")
                          .Help("markers reconstructed in the newest instant")
                          .Register(registry)
                          .Add({});
  markers_total_ = &prometheus::BuildCounter()
                        .Name("lvt_tracker_markers_total")
                        .Help("markers reconstructed (POINT_OK or POINT_EXTRAPOLATED)")
                        .Register(registry)
                        .Add({});
  rays_rejected_ = &prometheus::BuildCounter()
                        .Name("lvt_tracker_rays_rejected_total")
                        .Help("rays rejected by leave-one-out (likely reflections)")
                        .Register(registry)
                        .Add({});
  markers_rejected_by_body_ =
      &prometheus::BuildCounter()
           .Name("lvt_tracker_markers_rejected_by_body_total")
           .Help("markers left out by their rigid body's robust fit (POINT_REJECTED_BY_BODY)")
           .Register(registry)
           .Add({});
  auto& reflections = prometheus::BuildCounter()
                          .Name("lvt_tracker_markers_reflection_total")
                          .Help(
                              "markers whose rays a reflection of the [[surface]] survey was "
                              "predicted to pull, by outcome (docs/tracker.md, Reflections)")
                          .Register(registry);
  reflection_corrected_ = &reflections.Add({{"outcome", "corrected"}});
  reflection_uncorrected_ = &reflections.Add({{"outcome", "uncorrected"}});
  reflection_contradicted_ = &reflections.Add({{"outcome", "contradicted"}});
  rays_extrapolated_ = &prometheus::BuildCounter()
                            .Name("lvt_tracker_rays_extrapolated_total")
                            .Help("rays whose mirror angle was extrapolated")
                            .Register(registry)
                            .Add({});
  auto& instants = prometheus::BuildCounter()
                       .Name("lvt_tracker_instants_solved_total")
                       .Help("instants solved; forced = wait expired or overtaken")
                       .Register(registry);
  instants_complete_ = &instants.Add({{"forced", "false"}});
  instants_forced_ = &instants.Add({{"forced", "true"}});
  auto& bodies = prometheus::BuildCounter()
                     .Name("lvt_tracker_body_solutions_total")
                     .Help("rigid-body solutions by method")
                     .Register(registry);
  bodies_from_points_ = &bodies.Add({{"method", "points"}});
  bodies_from_rays_ = &bodies.Add({{"method", "rays"}});
  bodies_invalid_ = &bodies.Add({{"method", "invalid"}});
  write_errors_ = &prometheus::BuildCounter()
                       .Name("lvt_tracker_write_errors_total")
                       .Help("Markers3D / RigidBodyPose writes refused")
                       .Register(registry)
                       .Add({});
  bad_input_family_ = &prometheus::BuildCounter()
                           .Name("lvt_tracker_bad_input_total")
                           .Help("input refused, by reason (never fatal)")
                           .Register(registry);
}

void TrackerService::AddUnitLinks(prometheus::Registry& registry) {
  unit_stale_family_ = &prometheus::BuildGauge()
                            .Name("lvt_tracker_unit_stale")
                            .Help("1 while the unit is stale (frames stopped or writer gone)")
                            .Register(registry);
  unit_version_family_ = &prometheus::BuildGauge()
                              .Name("lvt_tracker_unit_calibration_version")
                              .Help("UnitCalibration version in use (0 = none)")
                              .Register(registry);
  unit_created_family_ =
      &prometheus::BuildGauge()
           .Name("lvt_tracker_unit_calibration_created_seconds")
           .Help("when the calibration in use was made, lab clock s (0 = unknown)")
           .Register(registry);
  unit_stale_events_family_ = &prometheus::BuildCounter()
                                   .Name("lvt_tracker_unit_stale_events_total")
                                   .Help("times a unit turned stale")
                                   .Register(registry);
  for (const config::UnitConfig& u : ctx_.lab().units) AddUnitLink(u.id, u.frame_rate_hz, &u);
}

TrackerService::UnitLink& TrackerService::AddUnitLink(int id,
                                                      double frame_rate_hz,
                                                      const config::UnitConfig* config) {
  UnitLink link;
  link.id = id;
  link.config = config;
  link.period_ns = frame_rate_hz > 0.0
                       ? static_cast<std::int64_t>(std::llround(1e9 / frame_rate_hz))
                       : 5'000'000;
  const std::string label = std::to_string(id);
  link.stale_gauge = &unit_stale_family_->Add({{"unit", label}});
  link.version_gauge = &unit_version_family_->Add({{"unit", label}});
  link.created_gauge = &unit_created_family_->Add({{"unit", label}});
  link.stale_events = &unit_stale_events_family_->Add({{"unit", label}});
  return units_[id] = link;
}

void TrackerService::OpenEntities() {
  // Requested deadline: 1.5 periods of the slowest unit, so it is compatible with every
  // gateway's offer (a request stricter than an offer never matches); faster units are
  // checked against their own period in CheckStale.
  dds::QosOptions frame_qos;
  frame_qos.rate_hz = MinFrameRate(ctx_.lab());
  frame_reader_ = std::make_unique<dds::Reader<lvt_CameraFrame>>(
      ctx_.participant(),
      frame_topic_,
      frame_qos,
      ctx_.DdsEvents(frame_topic_.name(), [this](const dds::Event& e) {
        if (e.kind == dds::EventKind::kDeadlineMissed && e.on_reader) {
          std::lock_guard<std::mutex> lock(deadline_mutex_);
          deadline_instances_.push_back(e.handle);
        }
      }));
  mirror_reader_ = std::make_unique<dds::Reader<lvt_MirrorState>>(
      ctx_.participant(), mirror_topic_, dds::QosOptions{}, ctx_.DdsEvents(mirror_topic_.name()));
  calibration_reader_ =
      std::make_unique<dds::Reader<lvt_UnitCalibration>>(ctx_.participant(),
                                                         calibration_topic_,
                                                         dds::QosOptions{},
                                                         ctx_.DdsEvents(calibration_topic_.name()));
  dds::QosOptions out_qos;
  out_qos.rate_hz = MaxFrameRate(ctx_.lab());
  markers_writer_ = std::make_unique<dds::Writer<lvt_Markers3D>>(
      ctx_.participant(), markers_topic_, out_qos, ctx_.DdsEvents(markers_topic_.name()));
  pose_writer_ = std::make_unique<dds::Writer<lvt_RigidBodyPose>>(
      ctx_.participant(), pose_topic_, out_qos, ctx_.DdsEvents(pose_topic_.name()));
  waitset_ = std::make_unique<dds::WaitSet>(ctx_.participant());
  waitset_->AttachDataAvailable(*frame_reader_, kFrameToken);
  waitset_->AttachDataAvailable(*mirror_reader_, kMirrorToken);
  waitset_->AttachDataAvailable(*calibration_reader_, kCalibrationToken);
}

TrackerService::~TrackerService() = default;

void TrackerService::CountBad(const std::string& reason) {
  auto it = bad_input_.find(reason);
  if (it == bad_input_.end())
    it = bad_input_.emplace(reason, &bad_input_family_->Add({{"reason", reason}})).first;
  it->second->Increment();
}

void TrackerService::CountUnknownUnit(const char* topic, int unit_id, std::int64_t now_ns) {
  // A unit being added sends frames before its calibration is published, at 200 Hz: every
  // sample is counted, but it is logged once per unit and topic every 5 s.
  constexpr std::int64_t kLogEveryNs = 5'000'000'000;
  std::int64_t& logged = unknown_unit_logged_ns_[{topic, unit_id}];
  if (logged != 0 && now_ns - logged < kLogEveryNs) {
    CountBad("unknown_unit");
    return;
  }
  logged = now_ns;
  CountBad("unknown_unit",
           std::string(topic) + " for unit " + std::to_string(unit_id) +
               ", which is not a [[unit]] of the lab config and has no UnitCalibration (logged "
               "once per 5 s; lvt_tracker_bad_input_total counts every sample)");
}

void TrackerService::CountBad(const std::string& reason, const std::string& detail) {
  CountBad(reason);
  ctx_.log().warn("bad input ({}): {}", reason, detail);
}

int TrackerService::LoadCalibrationFiles() {
  int loaded = 0;
  for (auto& [id, unit] : units_) {
    if (unit.config == nullptr) continue;
    const config::UnitConfig& u = *unit.config;
    if (u.internal_calibration.empty() && u.lvt_calibration.empty()) {
      ctx_.log().warn(
          "unit {}: no calibration files in the lab config; waiting for UnitCalibration", id);
      continue;
    }
    if (u.lvt_calibration.empty()) {
      CountBad("calibration_file", "unit " + std::to_string(id) + ": no lvt_calibration file");
      continue;
    }
    const wire::CalibrationOffer offer =
        calibrations_.OfferFiles(id, u.internal_calibration, u.lvt_calibration);
    if (offer.taken() && UseCalibration(offer.data)) ++loaded;
    if (offer.refused()) CountRefusal(offer.reason);
  }
  return loaded;
}

void TrackerService::WakeUp() { waitset_->Wake(); }

bool TrackerService::UseCalibration(const wire::UnitCalibrationData& data) {
  // The feed's checks (wire::FromSample, the file reader) are a superset of the core's, so
  // the core refusing (counted by the core as calibration_model) means they drifted apart.
  if (!core_.SetCalibration(data.unit_id, data.lvt.model, data.version)) {
    ctx_.log().error(
        "unit {}: calibration version {} refused by the tracker core: model not usable",
        data.unit_id,
        data.version);
    return false;
  }
  auto unit = units_.find(data.unit_id);
  if (unit == units_.end()) {
    // A unit that is no [[unit]] of the lab (the feed takes any unit for the tracker): its
    // frames are checked against the slowest lab unit's period, the rate the CameraFrame
    // reader's deadline is requested for (a faster unit is then seen stale a little late,
    // never falsely).
    const double slowest_hz = MinFrameRate(ctx_.lab());
    const double rate_hz = slowest_hz > 0.0 ? slowest_hz : 200.0;
    unit = units_.find(AddUnitLink(data.unit_id, rate_hz, nullptr).id);
    ctx_.log().info(
        "unit {} joined with calibration version {} (not in the lab config; frames "
        "expected at {} Hz or faster)",
        data.unit_id,
        data.version,
        rate_hz);
  }
  unit->second.version_gauge->Set(static_cast<double>(data.version));
  unit->second.created_gauge->Set(static_cast<double>(data.t_created_ns) * 1e-9);
  return true;
}

void TrackerService::CountRefusal(wire::CalibrationRefusal reason) {
  if (!wire::IsBadInput(reason)) return;
  // lvt_tracker_bad_input_total's reasons for calibrations (docs/tracker.md); the feed has
  // already logged the refusal and counted it by its own reason.
  switch (reason) {
    case wire::CalibrationRefusal::kUnknownUnit:
      CountBad("unknown_unit");
      break;
    case wire::CalibrationRefusal::kMalformedSample:
      CountBad("calibration_sample");
      break;
    default:
      CountBad("calibration_file");
      break;
  }
}

void TrackerService::TakeCalibrations() {
  for (;;) {
    dds::LoanedSamples<lvt_UnitCalibration> samples = calibration_reader_->Take(8);
    if (samples.empty()) return;
    for (const auto& s : samples) {
      if (!s.valid()) continue;
      const wire::CalibrationOffer offer = calibrations_.OfferSample(s.data);
      if (offer.taken()) UseCalibration(offer.data);
      if (offer.refused()) CountRefusal(offer.reason);
    }
  }
}

void TrackerService::TakeMirrorStates() {
  std::vector<std::pair<std::int64_t, double>> samples;
  for (;;) {
    dds::LoanedSamples<lvt_MirrorState> states = mirror_reader_->Take(64);
    if (states.empty()) return;
    for (const auto& s : states) {
      if (!s.valid()) continue;
      const int id = s.data.unit_id;
      if (units_.find(id) == units_.end()) {
        CountUnknownUnit("MirrorState", id, runtime::LabClockNs());
        continue;
      }
      MirrorSamplesFromState(s.data, samples);
      core_.AddMirrorSamples(id, samples);
    }
  }
}

void TrackerService::SetStale(UnitLink& unit, bool stale, const char* why, std::int64_t now_ns) {
  if (unit.stale == stale) return;
  unit.stale = stale;
  core_.SetUnitStale(unit.id, stale);
  unit.stale_gauge->Set(stale ? 1.0 : 0.0);
  if (stale) {
    unit.stale_events->Increment();
    unit.stale_since_ns = now_ns;
    unit.stale_why = why;
    unit.stale_logged = false;
  } else if (unit.stale_logged) {
    ctx_.log().info("unit {} back after {:.3f} s: {}",
                    unit.id,
                    static_cast<double>(now_ns - unit.stale_since_ns) * 1e-9,
                    why);
  } else {
    ++unit.brief_stale_spells;
  }
}

void TrackerService::TakeFrames(std::int64_t now_ns) {
  FrameInput frame;
  for (;;) {
    dds::LoanedSamples<lvt_CameraFrame> frames = frame_reader_->Take(64);
    if (frames.empty()) return;
    for (const auto& s : frames) {
      const int id = s.data.unit_id;
      auto unit = units_.find(id);
      if (unit == units_.end()) {
        if (s.valid()) CountUnknownUnit("CameraFrame", id, now_ns);
        continue;
      }
      if (!s.valid()) {
        // Instance state only: the gateway's writer is gone (killed or stopped).
        if (!s.alive()) SetStale(unit->second, true, "camera-gateway writer gone", now_ns);
        continue;
      }
      FrameFromSample(s.data, frame);
      const InputCounters before = core_.counters();
      core_.AddFrame(frame, now_ns);
      const InputCounters& after = core_.counters();
      if (after.frames_non_monotonic != before.frames_non_monotonic)
        ctx_.log().warn("unit {}: frame {} refused: exposure not after the unit's previous frame",
                        id,
                        frame.frame_seq);
      UnitLink& link = unit->second;
      link.last_frame_rx_ns = now_ns;
      link.has_frames = true;
      SetStale(link, false, "frames again", now_ns);
    }
  }
}

void TrackerService::CheckStale(std::int64_t now_ns) {
  std::vector<dds_instance_handle_t> handles;
  {
    std::lock_guard<std::mutex> lock(deadline_mutex_);
    handles.swap(deadline_instances_);
  }
  for (dds_instance_handle_t h : handles) {
    lvt_CameraFrame key{};
    if (dds_instance_get_key(frame_reader_->handle(), h, &key) != DDS_RETCODE_OK) continue;
    auto unit = units_.find(key.unit_id);
    // A deadline event can race a frame taken in this same pass: trust it only when no frame
    // came within the last period.
    if (unit != units_.end() && now_ns - unit->second.last_frame_rx_ns > unit->second.period_ns)
      SetStale(unit->second, true, "CameraFrame deadline missed", now_ns);
  }
  for (auto& [id, unit] : units_) {
    if (unit.stale && !unit.stale_logged && now_ns - unit.stale_since_ns >= kLoggedStaleSpellNs) {
      ctx_.log().warn("unit {} stale: {}", id, unit.stale_why);
      unit.stale_logged = true;
    }
    if (!unit.has_frames || unit.stale) continue;
    const double age = static_cast<double>(now_ns - unit.last_frame_rx_ns);
    if (age > options_.stale_after_periods * static_cast<double>(unit.period_ns))
      SetStale(unit, true, "no frame for stale_after_periods frame periods", now_ns);
  }
}

void TrackerService::Publish(const std::vector<Solution>& solutions) {
  for (const Solution& s : solutions) {
    ToSamples(s, samples_);
    lvt_Markers3D& sample = samples_.markers();
    const std::int64_t published_ns = runtime::LabClockNs();
    sample.t_published_ns = published_ns;
    const dds::Status status = markers_writer_->Write(sample);
    if (!status.ok()) {
      write_errors_->Increment();
      ctx_.log().error("{}", status.message());
    } else {
      ++published_;
      const double latency_s = static_cast<double>(published_ns - s.t_ns) * 1e-9;
      latency_->Observe(latency_s);
      recent_latency_us_.push_back(latency_s * 1e6);
    }
    int tracked = 0;
    for (const MarkerSolution& m : s.markers) {
      if (m.quality == kPointHighSkew || m.quality == kPointRejectedByBody ||
          m.quality == kPointReflectionUncorrected)
        continue;
      ++tracked;
      skew_->Observe(m.skew_normalized);
    }
    markers_tracked_->Set(tracked);
    markers_total_->Increment(tracked);
    rays_rejected_->Increment(s.stats.rays_rejected);
    markers_rejected_by_body_->Increment(s.stats.markers_rejected_by_body);
    reflection_corrected_->Increment(s.stats.markers_reflection_corrected);
    reflection_uncorrected_->Increment(s.stats.markers_reflection_uncorrected);
    reflection_contradicted_->Increment(s.stats.markers_reflection_contradicted);
    rays_extrapolated_->Increment(s.stats.rays_extrapolated);
    (s.stats.forced ? instants_forced_ : instants_complete_)->Increment();

    for (lvt_RigidBodyPose& pose : samples_.poses()) {
      pose.t_published_ns = runtime::LabClockNs();
      const dds::Status ps = pose_writer_->Write(pose);
      if (!ps.ok()) {
        write_errors_->Increment();
        ctx_.log().error("{}", ps.message());
      }
    }
    for (const BodySolution& b : s.bodies)
      (b.valid ? (b.from_rays ? bodies_from_rays_ : bodies_from_points_) : bodies_invalid_)
          ->Increment();
  }
}

void TrackerService::ExportCounters() {
  const InputCounters& c = core_.counters();
  const std::pair<const char*, std::uint64_t> all[] = {
      {"frame_bad_unit", c.frames_bad_unit},
      {"frame_bad_time", c.frames_bad_time},
      {"frame_non_monotonic", c.frames_non_monotonic},
      {"frame_late", c.frames_late},
      {"frame_uncalibrated", c.frames_uncalibrated},
      {"marker_bad_id", c.markers_bad_id},
      {"marker_non_finite", c.markers_non_finite},
      {"marker_duplicate", c.markers_duplicate},
      {"mirror_bad_unit", c.mirror_samples_bad_unit},
      {"mirror_non_finite", c.mirror_samples_non_finite},
      {"mirror_non_monotonic", c.mirror_samples_non_monotonic},
      {"calibration_model", c.calibrations_refused},
  };
  for (const auto& [reason, value] : all) {
    std::uint64_t& done = exported_[reason];
    if (value == done) continue;
    auto it = bad_input_.find(reason);
    if (it == bad_input_.end())
      it = bad_input_.emplace(reason, &bad_input_family_->Add({{"reason", reason}})).first;
    it->second->Increment(static_cast<double>(value - done));
    done = value;
  }
}

void TrackerService::Step(std::chrono::nanoseconds timeout) {
  waitset_->Wait(timeout);
  // Calibration and mirror samples first: a frame taken in this pass may need both.
  TakeCalibrations();
  TakeMirrorStates();
  const std::int64_t now_ns = runtime::LabClockNs();
  TakeFrames(now_ns);
  CheckStale(now_ns);
  Publish(core_.Poll(runtime::LabClockNs()));
  ExportCounters();
  ctx_.Heartbeat();

  const std::int64_t t = runtime::LabClockNs();
  if (t >= next_summary_ns_) {
    if (next_summary_ns_ != 0) {
      std::string stale, brief;
      for (auto& [id, u] : units_) {
        if (u.stale) stale += (stale.empty() ? "" : ",") + std::to_string(id);
        if (u.brief_stale_spells > 0)
          brief +=
              fmt::format("{}unit {} x{}", brief.empty() ? "" : ", ", id, u.brief_stale_spells);
        u.brief_stale_spells = 0;
      }
      ctx_.log().info(
          "{} instants published, latency p50 {:.0f} us p99 {:.0f} us, {} frames, bad input {}, "
          "stale units [{}], brief stale spells [{}]",
          published_,
          Percentile(recent_latency_us_, 0.5),
          Percentile(recent_latency_us_, 0.99),
          core_.counters().frames,
          core_.counters().bad_input(),
          stale,
          brief);
    }
    recent_latency_us_.clear();
    next_summary_ns_ = t + static_cast<std::int64_t>(options_.summary_period_s * 1e9);
  }
}

}  // namespace lvt::tracker
