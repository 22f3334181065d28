#include "gateway.h"

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>
#include <spdlog/spdlog.h>

#include <array>
#include <cmath>
#include <span>
#include <system_error>

#include "dds/sample_util.h"
#include "runtime/service.h"

namespace lvt::camera_gateway {

// The core's status enum is cast to the IDL one when a frame is written.
static_assert(static_cast<int>(MarkerStatus::kOk) == lvt_MARKER_OK);
static_assert(static_cast<int>(MarkerStatus::kNotSeen) == lvt_MARKER_NOT_SEEN);
static_assert(static_cast<int>(MarkerStatus::kLowIntensity) == lvt_MARKER_LOW_INTENSITY);
static_assert(static_cast<int>(MarkerStatus::kSaturated) == lvt_MARKER_SATURATED);
static_assert(static_cast<int>(MarkerStatus::kOutsideLut) == lvt_MARKER_OUTSIDE_LUT);
static_assert(kMaxMarkers == lvt_MAX_MARKERS);

namespace {

std::int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

struct Gateway::Metrics {
  prometheus::Counter* frames = nullptr;
  prometheus::Counter* markers = nullptr;
  std::array<prometheus::Counter*, kMarkerStatusCount> by_status{};
  std::array<prometheus::Counter*, kMarkerStatusCount> rejected{};  // null for ok / not_seen
  std::array<prometheus::Counter*, kInputRejectCount> bad_input{};
  prometheus::Counter* bad_input_driver = nullptr;
  prometheus::Counter* deadline_missed = nullptr;
  prometheus::Counter* frames_missing = nullptr;
  prometheus::Counter* publish_errors = nullptr;
  prometheus::Counter* calibration_applied = nullptr;
  prometheus::Counter* calibration_refused = nullptr;
  prometheus::Counter* calibration_ignored = nullptr;
  prometheus::Gauge* calibration_version = nullptr;
  prometheus::Gauge* stale = nullptr;

  explicit Metrics(prometheus::Registry& registry) {
    frames = &prometheus::BuildCounter()
                  .Name("lvt_camera_gateway_frames_total")
                  .Help("CameraFrame samples published")
                  .Register(registry)
                  .Add({});
    markers = &prometheus::BuildCounter()
                   .Name("lvt_camera_gateway_markers_total")
                   .Help("markers in published frames (every status)")
                   .Register(registry)
                   .Add({});
    auto& status_family = prometheus::BuildCounter()
                              .Name("lvt_camera_gateway_marker_status_total")
                              .Help("markers in published frames by MarkerStatus")
                              .Register(registry);
    auto& rejected_family = prometheus::BuildCounter()
                                .Name("lvt_camera_gateway_rejected_points_total")
                                .Help("detected points not usable for reconstruction, by reason")
                                .Register(registry);
    for (int s = 0; s < kMarkerStatusCount; ++s) {
      const std::string label(ToString(static_cast<MarkerStatus>(s)));
      by_status[static_cast<std::size_t>(s)] = &status_family.Add({{"status", label}});
      const auto status = static_cast<MarkerStatus>(s);
      if (status != MarkerStatus::kOk && status != MarkerStatus::kNotSeen) {
        rejected[static_cast<std::size_t>(s)] = &rejected_family.Add({{"reason", label}});
      }
    }
    auto& bad_family = prometheus::BuildCounter()
                           .Name("lvt_camera_gateway_bad_input_total")
                           .Help("input frames refused, by reason (never published)")
                           .Register(registry);
    for (int r = 1; r < kInputRejectCount; ++r) {
      bad_input[static_cast<std::size_t>(r)] =
          &bad_family.Add({{"reason", std::string(ToString(static_cast<InputReject>(r)))}});
    }
    bad_input_driver = &bad_family.Add({{"reason", "driver"}});
    deadline_missed = &prometheus::BuildCounter()
                           .Name("lvt_camera_gateway_input_deadline_missed_total")
                           .Help("frame periods without input after the deadline (1.5 periods)")
                           .Register(registry)
                           .Add({});
    frames_missing = &prometheus::BuildCounter()
                          .Name("lvt_camera_gateway_input_frames_missing_total")
                          .Help("frames missing from the input (frame_seq gaps)")
                          .Register(registry)
                          .Add({});
    publish_errors = &prometheus::BuildCounter()
                          .Name("lvt_camera_gateway_publish_errors_total")
                          .Help("CameraFrame writes that failed")
                          .Register(registry)
                          .Add({});
    auto& calibration_family = prometheus::BuildCounter()
                                   .Name("lvt_camera_gateway_calibrations_total")
                                   .Help("UnitCalibration samples for this unit, by outcome")
                                   .Register(registry);
    calibration_applied = &calibration_family.Add({{"result", "applied"}});
    calibration_refused = &calibration_family.Add({{"result", "refused"}});
    calibration_ignored = &calibration_family.Add({{"result", "not_newer"}});
    calibration_version = &prometheus::BuildGauge()
                               .Name("lvt_camera_gateway_calibration_version")
                               .Help("internal calibration version in use (0 = uncorrected)")
                               .Register(registry)
                               .Add({});
    stale = &prometheus::BuildGauge()
                 .Name("lvt_camera_gateway_input_stale")
                 .Help("1 while the input is past its deadline")
                 .Register(registry)
                 .Add({});
  }
};

namespace {

dds::QosOptions FrameQos(const config::UnitConfig& unit) {
  dds::QosOptions qos;
  qos.rate_hz = unit.frame_rate_hz;  // DEADLINE 1.5 frame periods (dds.md)
  return qos;
}

dds::EventOptions Events(const GatewayEnvironment& env, const std::string& topic) {
  return env.dds_events ? env.dds_events(topic) : dds::EventOptions{};
}

}  // namespace

Gateway::Gateway(const dds::Participant& participant,
                 const config::UnitConfig& unit,
                 GatewayConfig config,
                 std::unique_ptr<CameraDriver> driver,
                 GatewayEnvironment environment)
    : unit_id_(unit.id),
      config_(std::move(config)),
      correction_(UnitCorrection::Uncorrected(config_.nominal_principal_distance_su)),
      driver_(std::move(driver)),
      env_(std::move(environment)),
      metrics_(std::make_unique<Metrics>(*env_.metrics)),
      checker_(unit.id),
      staleness_(dds::DeadlineNs(FrameQos(unit)),
                 static_cast<std::int64_t>(std::llround(1e9 / unit.frame_rate_hz))),
      calibrations_({.units = {unit.id},
                     .lab_units = env_.lab_unit_ids,
                     .metric_prefix = "lvt_camera_gateway"},
                    *env_.log,
                    *env_.metrics),
      frame_topic_(participant),
      frame_writer_(participant, frame_topic_, FrameQos(unit), Events(env_, "CameraFrame")),
      calibration_topic_(participant),
      calibration_reader_(
          participant, calibration_topic_, dds::QosOptions{}, Events(env_, "UnitCalibration")) {
  metrics_->calibration_version->Set(correction_.version);
  env_.log->info("unit {}: input {}, correction {} (version {}, d = {} SU, u_p = ({}, {}) SU)",
                 unit_id_,
                 driver_->Describe(),
                 correction_.source,
                 correction_.version,
                 correction_.intrinsics.principal_distance_su,
                 correction_.intrinsics.principal_point_su.x(),
                 correction_.intrinsics.principal_point_su.y());
  UpdateState();
}

Gateway::~Gateway() = default;

void Gateway::Flush(std::chrono::nanoseconds timeout) const {
  (void)frame_writer_.WaitForAcks(timeout);
}

bool Gateway::WaitForReader(std::chrono::nanoseconds timeout) const {
  return frame_writer_.WaitForReaders(1, timeout).ok();
}

void Gateway::LogLimited(const std::string& kind, const std::string& text) {
  // The first kLogBurst lines of each kind are all logged, so each bad message of a damaged
  // replay file or each refused frame of a short fault is named; after that at most one line
  // per kind per 5 s, with the count of the ones suppressed since, so a flood of bad input
  // cannot flood the journal (the metrics count every one).
  constexpr std::uint64_t kLogBurst = 100;
  const auto now = std::chrono::steady_clock::now();
  LogState* state = nullptr;
  for (auto& [k, s] : log_states_) {
    if (k == kind) state = &s;
  }
  if (state == nullptr) {
    log_states_.push_back({kind, LogState{}});
    state = &log_states_.back().second;
    state->last = now - std::chrono::seconds(10);
  }
  if (state->logged >= kLogBurst && now - state->last < std::chrono::seconds(5)) {
    ++state->suppressed;
    return;
  }
  if (state->suppressed > 0) {
    env_.log->warn("{} ({} more like it since the last report)", text, state->suppressed);
  } else {
    env_.log->warn("{}", text);
  }
  state->suppressed = 0;
  state->last = now;
  ++state->logged;
}

StartCalibration Gateway::LoadCalibrationFile(const config::UnitConfig& unit) {
  StartCalibration out;
  if (unit.internal_calibration.empty()) {
    out.note = "no internal_calibration in [[unit]] id = " + std::to_string(unit.id);
    return out;
  }
  std::error_code ec;
  if (!std::filesystem::exists(unit.internal_calibration, ec)) {
    // The config documents the key as "may not exist yet": the calibrator writes it later and
    // publishes it on UnitCalibration, which the gateway takes without a restart.
    out.note =
        "internal calibration file " + unit.internal_calibration.string() + " does not exist yet";
    return out;
  }
  const wire::CalibrationOffer offer =
      calibrations_.OfferFiles(unit.id, unit.internal_calibration, "");
  if (!offer.taken()) {
    out.error =
        "[[unit]] id = " + std::to_string(unit.id) + " internal_calibration: " + offer.detail;
    return out;
  }
  UseCalibration(offer.data, unit.internal_calibration.string());
  out.from_file = true;
  return out;
}

void Gateway::UseCalibration(const wire::UnitCalibrationData& data, const std::string& source) {
  correction_.version = data.version;
  correction_.intrinsics = data.internal.Intrinsics();
  correction_.table = data.internal.table;
  correction_.source = source;
  metrics_->calibration_version->Set(correction_.version);
  UpdateState();  // the feed logged the change; the state message names the table in use
}

void Gateway::TakeCalibrations() {
  // Take (not read): each sample is judged once; the state is the correction in use.
  for (;;) {
    dds::Status status;
    const dds::LoanedSamples<lvt_UnitCalibration> samples = calibration_reader_.Take(8, &status);
    if (!status.ok() || samples.empty()) return;
    for (const auto& s : samples) {
      if (!s.valid()) continue;
      const wire::CalibrationOffer offer = calibrations_.OfferSample(s.data);
      if (offer.taken()) {
        const wire::UnitCalibrationData& d = offer.data;
        UseCalibration(
            d,
            "UnitCalibration v" + std::to_string(d.version) +
                (d.internal_calibration_file.empty() ? std::string()
                                                     : " (" + d.internal_calibration_file + ")"));
        ++counters_.calibrations_applied;
        metrics_->calibration_applied->Increment();
      } else if (offer.refused() && offer.reason == wire::CalibrationRefusal::kNotNewer) {
        ++counters_.calibrations_ignored;
        metrics_->calibration_ignored->Increment();
      } else if (offer.refused() && offer.reason == wire::CalibrationRefusal::kMalformedSample) {
        // A sample for a unit the lab does not have is not "for this unit": it is counted in
        // the feed's lvt_camera_gateway_calibration_refused_total only.
        ++counters_.calibrations_refused;
        metrics_->calibration_refused->Increment();
      }
    }
  }
}

void Gateway::Step(std::chrono::nanoseconds timeout) {
  TakeCalibrations();
  frames_.clear();
  driver_->Poll(timeout, frames_);
  const std::int64_t now = SteadyNs();
  for (RawFrame& frame : frames_) HandleFrame(frame);
  if (!frames_.empty()) staleness_.OnFrame(now);
  if (const std::uint64_t misses = staleness_.Poll(now); misses > 0) {
    counters_.input_deadline_misses += misses;
    metrics_->deadline_missed->Increment(static_cast<double>(misses));
  }
  if (const std::uint64_t d = driver_->input_deadline_misses(); d > driver_misses_seen_) {
    counters_.input_deadline_misses += d - driver_misses_seen_;
    metrics_->deadline_missed->Increment(static_cast<double>(d - driver_misses_seen_));
    driver_misses_seen_ = d;
  }
  if (const std::uint64_t bad = driver_->bad_input(); bad > driver_bad_input_seen_) {
    metrics_->bad_input_driver->Increment(static_cast<double>(bad - driver_bad_input_seen_));
    driver_bad_input_seen_ = bad;
  }
  for (const std::string& message : driver_->TakeBadInputMessages()) {
    LogLimited("driver", "unit " + std::to_string(unit_id_) + ": bad input: " + message);
  }
  if (const std::uint64_t missing = checker_.frames_missing(); missing > missing_seen_) {
    metrics_->frames_missing->Increment(static_cast<double>(missing - missing_seen_));
    missing_seen_ = missing;
  }
  metrics_->stale->Set(staleness_.stale() ? 1.0 : 0.0);
  UpdateState();
}

void Gateway::HandleFrame(RawFrame& frame) {
  const InputCheck check = checker_.Check(frame);
  if (!check.ok()) {
    ++counters_.frames_rejected;
    metrics_->bad_input[static_cast<std::size_t>(check.reason)]->Increment();
    // A replayed frame is named by its line in the file, a live one by its frame_seq.
    const std::string origin = driver_->Origin(frame);
    const std::string where = origin.empty() ? std::string() : origin + ": ";
    LogLimited(std::string(ToString(check.reason)),
               "unit " + std::to_string(unit_id_) + ": " + where + "input frame_seq " +
                   std::to_string(frame.frame_seq) + " refused (" +
                   std::string(ToString(check.reason)) + "): " + check.detail);
    return;
  }
  CorrectFrame(frame, correction_, config_.thresholds, corrected_);
  Publish(corrected_);
}

void Gateway::Publish(const CorrectedFrame& frame) {
  wire_markers_.resize(frame.markers.size());
  for (std::size_t i = 0; i < frame.markers.size(); ++i) {
    const CorrectedMarker& m = frame.markers[i];
    lvt_CameraMarker& w = wire_markers_[i];
    w.marker_id = m.marker_id;
    w.status = static_cast<lvt_MarkerStatus>(m.status);
    w.u_raw_su = m.u_raw_su;
    w.v_raw_su = m.v_raw_su;
    w.intensity = m.intensity;
    w.u_corrected_su = m.u_corrected_su;
    w.v_corrected_su = m.v_corrected_su;
    w.u_normalized = m.u_normalized;
    w.v_normalized = m.v_normalized;
    w.t_sample_ns = m.t_sample_ns;
  }
  lvt_CameraFrame sample{};
  sample.unit_id = frame.unit_id;
  sample.frame_seq = frame.frame_seq;
  sample.t_exposure_start_ns = frame.t_exposure_start_ns;
  sample.t_exposure_end_ns = frame.t_exposure_end_ns;
  sample.internal_calibration_version = frame.internal_calibration_version;
  sample.principal_distance_su = frame.principal_distance_su;
  dds::BorrowSequence(sample.markers, std::span<lvt_CameraMarker>(wire_markers_));
  sample.t_published_ns = runtime::LabClockNs();
  if (const dds::Status s = frame_writer_.Write(sample); !s.ok()) {
    ++counters_.publish_errors;
    metrics_->publish_errors->Increment();
    LogLimited("publish", "unit " + std::to_string(unit_id_) + ": " + s.message());
    return;
  }
  ++counters_.frames_published;
  counters_.markers += frame.markers.size();
  metrics_->frames->Increment();
  metrics_->markers->Increment(static_cast<double>(frame.markers.size()));
  for (int s = 0; s < kMarkerStatusCount; ++s) {
    const int n = frame.status_counts[static_cast<std::size_t>(s)];
    if (n == 0) continue;
    metrics_->by_status[static_cast<std::size_t>(s)]->Increment(n);
    if (prometheus::Counter* r = metrics_->rejected[static_cast<std::size_t>(s)]) r->Increment(n);
  }
}

void Gateway::UpdateState() {
  bool degraded = false;
  std::string message;
  if (staleness_.stale()) {
    degraded = true;
    message = "input stale: no frame from " + driver_->Describe() + " within its deadline";
  } else if (!correction_.corrected()) {
    degraded = true;
    message =
        "uncorrected (nominal d = " + std::to_string(correction_.intrinsics.principal_distance_su) +
        " SU, principal point 2048, 2048): no internal calibration yet";
  } else {
    message = "correcting with internal calibration v" + std::to_string(correction_.version) +
              " from " + correction_.source;
  }
  if (reported_once_ && degraded == reported_degraded_ && message == reported_message_) return;
  reported_once_ = true;
  reported_degraded_ = degraded;
  reported_message_ = message;
  if (env_.on_state) env_.on_state(degraded, message);
}

}  // namespace lvt::camera_gateway
