#include "mirror_controller_service.h"

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <span>

#include "dds/sample_util.h"
#include "geometry/row_major.h"

namespace lvt::mirror_controller {
namespace {

using Clock = std::chrono::steady_clock;

// The controller takes its own unit's calibrations; the others' on the shared topic are
// passed over.
wire::CalibrationFeedSetup FeedSetup(const config::LabConfig& lab, int unit_id) {
  wire::CalibrationFeedSetup setup;
  setup.units = {unit_id};
  for (const config::UnitConfig& u : lab.units) setup.lab_units.push_back(u.id);
  setup.metric_prefix = "lvt_mirror";
  return setup;
}

bool UsableStatus(lvt_MarkerStatus status) {
  // Pointing needs a direction, not accuracy: a weak or saturated spot still says where the
  // marker is. OUTSIDE_LUT points are not corrected (no u'), NOT_SEEN have no coordinates.
  return status == lvt_MARKER_OK || status == lvt_MARKER_LOW_INTENSITY ||
         status == lvt_MARKER_SATURATED;
}

}  // namespace

struct MirrorControllerService::Metrics {
  prometheus::Gauge* mode = nullptr;
  prometheus::Gauge* fault = nullptr;
  prometheus::Gauge* angle = nullptr;
  prometheus::Gauge* velocity_cmd = nullptr;
  prometheus::Gauge* accel_cmd = nullptr;
  prometheus::Gauge* pointing_error = nullptr;
  prometheus::Gauge* markers_used = nullptr;
  prometheus::Gauge* feedforward = nullptr;
  prometheus::Gauge* feedforward_source = nullptr;
  prometheus::Gauge* in_position = nullptr;
  prometheus::Counter* encoder_samples = nullptr;
  prometheus::Counter* encoder_gaps = nullptr;
  prometheus::Counter* frames = nullptr;
  prometheus::Counter* markers3d = nullptr;
  prometheus::Counter* accepted = nullptr;
  prometheus::Counter* duplicate = nullptr;
  std::map<RefuseReason, prometheus::Counter*> refused;
  prometheus::Counter* stale_holds = nullptr;
  prometheus::Counter* searches = nullptr;
  prometheus::Counter* reacquisitions = nullptr;
  prometheus::Counter* soft_limit = nullptr;
  prometheus::Counter* encoder_lost = nullptr;
  std::map<std::string, prometheus::Counter*> bad_input;
  prometheus::Counter* states = nullptr;
  prometheus::Counter* servo_commands = nullptr;
  prometheus::Counter* write_errors = nullptr;
  ControllerCounters synced;  // what the counters above already hold
};

MirrorControllerService::MirrorControllerService(runtime::ServiceContext& ctx, ServiceConfig config)
    : ctx_(ctx),
      config_(std::move(config)),
      controller_(config_.params, config_.limits, std::nullopt),
      encoder_topic_(ctx.participant(), config_.unit_id),
      frame_topic_(ctx.participant(), config_.unit_id),
      markers_topic_(ctx.participant()),
      command_topic_(ctx.participant()),
      state_topic_(ctx.participant()),
      servo_topic_(ctx.participant()),
      // Readers request no deadline: a writer that offers none (the virtual lab's encoder) or
      // a different one still matches; staleness is judged on the lab clock by the core.
      encoder_reader_(ctx.participant(),
                      encoder_topic_,
                      dds::QosOptions{.rate_hz = 0.0, .history_depth = 512},
                      ctx.DdsEvents("EncoderSample")),
      frame_reader_(ctx.participant(),
                    frame_topic_,
                    dds::QosOptions{.rate_hz = 0.0, .history_depth = 64},
                    ctx.DdsEvents("CameraFrame")),
      markers_reader_(ctx.participant(),
                      markers_topic_,
                      dds::QosOptions{.rate_hz = 0.0, .history_depth = 64},
                      ctx.DdsEvents("Markers3D")),
      command_reader_(
          ctx.participant(), command_topic_, dds::QosOptions{}, ctx.DdsEvents("MirrorCommand")),
      // MirrorState is written and promised once per frame period (state_cadence.h,
      // docs/topics.md): its readers use it at frame rate.
      state_writer_(ctx.participant(),
                    state_topic_,
                    dds::QosOptions{.rate_hz = config_.params.frame_rate_hz},
                    ctx.DdsEvents("MirrorState")),
      servo_writer_(
          ctx.participant(), servo_topic_, dds::QosOptions{}, ctx.DdsEvents("ServoCommand")),
      calibration_topic_(ctx.participant()),
      calibration_reader_(ctx.participant(),
                          calibration_topic_,
                          dds::QosOptions{},
                          ctx.DdsEvents("UnitCalibration")),
      metrics_(std::make_unique<Metrics>()),
      calibrations_(FeedSetup(ctx.lab(), config_.unit_id), ctx.log(), ctx.metrics()),
      cadence_(config_.params.frame_rate_hz, lvt_MAX_ENCODER_SAMPLES) {
  pending_samples_.reserve(lvt_MAX_ENCODER_SAMPLES);
  prometheus::Registry& r = ctx.metrics();
  auto gauge = [&](const std::string& name, const std::string& help) {
    return &prometheus::BuildGauge().Name(name).Help(help).Register(r).Add({});
  };
  auto counter = [&](const std::string& name, const std::string& help) {
    return &prometheus::BuildCounter().Name(name).Help(help).Register(r).Add({});
  };
  Metrics& m = *metrics_;
  m.mode = gauge("lvt_mirror_mode",
                 "Reported mode, lvt::MirrorMode: 0 idle, 1 hold, 2 goto, 3 track, 4 fault, 5 "
                 "search");
  m.fault = gauge("lvt_mirror_fault",
                  "Fault reason: 0 none, 1 frames stale, 2 encoder fault, 3 encoder stale");
  m.angle = gauge("lvt_mirror_encoder_angle_rad", "Newest encoder angle, rad");
  m.velocity_cmd = gauge("lvt_mirror_commanded_velocity_rad_s", "Last velocity command, rad/s");
  m.accel_cmd =
      gauge("lvt_mirror_commanded_accel_rad_s2", "Acceleration of the last command, rad/s^2");
  m.pointing_error = gauge("lvt_mirror_pointing_error_rad", "TRACK pointing error (eq. 6.1), rad");
  m.markers_used = gauge("lvt_mirror_markers_used", "Active markers in the newest frame");
  m.feedforward = gauge("lvt_mirror_feedforward_rad_s", "3D feed-forward rate, rad/s (0: none)");
  m.feedforward_source = gauge("lvt_mirror_feedforward_source",
                               "Feed-forward from: 0 none, 1 tracker 3D, 2 the camera's frames");
  m.in_position = gauge("lvt_mirror_in_position", "1 when MirrorState.in_position");
  m.encoder_samples = counter("lvt_mirror_encoder_samples_total", "Encoder samples used");
  m.encoder_gaps = counter("lvt_mirror_encoder_gaps_total", "Encoder samples missing (seq gaps)");
  m.frames = counter("lvt_mirror_frames_total", "Camera frames of this unit used");
  m.markers3d = counter("lvt_mirror_markers3d_total", "Markers3D samples taken");
  m.accepted = counter("lvt_mirror_commands_accepted_total", "MirrorCommands acted on");
  m.duplicate =
      counter("lvt_mirror_commands_duplicate_total", "MirrorCommands with an already used seq");
  auto& refused = prometheus::BuildCounter()
                      .Name("lvt_mirror_commands_refused_total")
                      .Help("MirrorCommands refused, by reason")
                      .Register(r);
  for (RefuseReason reason : {RefuseReason::kUnknownMode,
                              RefuseReason::kNonFinite,
                              RefuseReason::kBeyondSoftLimits,
                              RefuseReason::kBadMarkerId}) {
    m.refused[reason] = &refused.Add({{"reason", ToString(reason)}});
  }
  m.stale_holds = counter("lvt_mirror_stale_frame_holds_total",
                          "Holds (FAULT) entered because camera frames went stale");
  m.searches = counter("lvt_mirror_searches_total", "SEARCH entered");
  m.reacquisitions = counter("lvt_mirror_reacquisitions_total", "SEARCH ended by markers seen");
  m.soft_limit = counter("lvt_mirror_soft_limit_clamps_total", "Commands cut by a soft limit");
  m.encoder_lost = counter("lvt_mirror_encoder_lost_total", "Encoder stream stopped (FAULT)");
  auto& bad = prometheus::BuildCounter()
                  .Name("lvt_mirror_bad_input_total")
                  .Help("Input rejected, by kind (never used, never fatal)")
                  .Register(r);
  for (const char* kind : {"encoder", "frame", "marker", "point3d", "calibration"})
    m.bad_input[kind] = &bad.Add({{"input", kind}});
  m.states = counter("lvt_mirror_states_total", "MirrorState samples published");
  m.servo_commands = counter("lvt_mirror_servo_commands_total", "ServoCommand samples written");
  m.write_errors = counter("lvt_mirror_write_errors_total", "DDS writes that failed");
  last_encoder_wall_ = Clock::now();
  last_metrics_sync_ = Clock::now();
  last_warning_ = Clock::now() - std::chrono::seconds(10);
  last_logged_mode_ = controller_.state().mode;
  // A debug aid for the live system, where the controller runs inside `lvt up` with no other
  // handle on it: with LVT_MIRROR_TRACE_DIR set, every control step is written to
  // <dir>/mirror-<unit>.csv (docs/mirror-controller.md, "Trace").
  if (const char* dir = std::getenv("LVT_MIRROR_TRACE_DIR"); dir != nullptr && *dir != '\0') {
    const std::string path =
        std::string(dir) + "/mirror-" + std::to_string(config_.unit_id) + ".csv";
    trace_ = std::fopen(path.c_str(), "w");
    if (trace_ == nullptr) {
      ctx_.log().warn("LVT_MIRROR_TRACE_DIR: cannot write {}", path);
    } else {
      ctx_.log().info("tracing every control step to {}", path);
      std::fprintf(trace_,
                   "wall_ns,t_ns,samples,mode,angle_rad,velocity_rad_s,cmd_velocity_rad_s,"
                   "pointing_error_rad,feedforward_rad_s,markers_used,frame_age_s,sample_age_s,"
                   "markers3d_age_s,markers3d_fresh,target_angle_rad,feedforward_source\n");
    }
  }
}

MirrorControllerService::~MirrorControllerService() {
  if (trace_ != nullptr) std::fclose(trace_);
}

void MirrorControllerService::Trace(std::size_t encoder_samples) {
  if (trace_ == nullptr) return;
  const ControllerState& st = controller_.state();
  std::fprintf(trace_,
               "%lld,%lld,%zu,%d,%.6f,%.4f,%.4f,%.5f,%.4f,%d,%.4f,%.4f,%.4f,%d,%.5f,%d\n",
               static_cast<long long>(runtime::LabClockNs()),
               static_cast<long long>(st.t_ns),
               encoder_samples,
               static_cast<int>(st.mode),
               st.encoder_angle_rad,
               st.velocity_rad_s,
               st.commanded_velocity_rad_s,
               st.pointing_error_rad,
               st.feedforward_active ? st.feedforward_rad_s : 0.0,
               st.markers_used,
               st.frame_age_s,
               st.sample_age_s,
               st.markers3d_age_s,
               st.markers3d_fresh,
               st.target_angle_rad,
               static_cast<int>(st.feedforward_source));
}

void MirrorControllerService::WaitForInput(std::chrono::nanoseconds timeout) {
  encoder_reader_.WaitForData(timeout);
}

void MirrorControllerService::WarnBadInput(const std::string& what) {
  const auto now = Clock::now();
  if (now - last_warning_ < std::chrono::seconds(5)) {
    ++suppressed_warnings_;
    return;
  }
  ctx_.log().warn("{}{}",
                  what,
                  suppressed_warnings_ > 0 ? " (" + std::to_string(suppressed_warnings_) +
                                                 " more since the last warning)"
                                           : std::string());
  suppressed_warnings_ = 0;
  last_warning_ = now;
}

void MirrorControllerService::TakeCommands() {
  for (const auto& s : command_reader_.Take()) {
    if (!s.valid() || s.data.unit_id != config_.unit_id) continue;
    CommandInput c;
    c.seq = s.data.seq;
    c.mode = static_cast<int>(s.data.mode);
    c.target_angle_rad = s.data.target_angle_rad;
    c.issuer = std::string(dds::GetString(s.data.issuer));
    for (unsigned short id : dds::ViewSequence(s.data.track_marker_ids))
      c.track_marker_ids.push_back(id);
    const CommandResult r = controller_.OnCommand(c);
    if (r.accepted) {
      ctx_.log().info("MirrorCommand seq {} from \"{}\": {}{}",
                      c.seq,
                      c.issuer,
                      ToString(controller_.state().requested_mode),
                      controller_.state().requested_mode == Mode::kGoto
                          ? " " + std::to_string(c.target_angle_rad) + " rad"
                          : std::string());
    } else if (!r.duplicate) {
      ctx_.log().warn("MirrorCommand seq {} from \"{}\" refused ({}): {}",
                      c.seq,
                      c.issuer,
                      ToString(r.reason),
                      r.message);
    }
  }
}

void MirrorControllerService::TakeFrames() {
  for (const auto& s : frame_reader_.Take()) {
    if (!s.valid() || s.data.unit_id != config_.unit_id) continue;
    cadence_.OnFrame(s.data.t_exposure_end_ns);
    FrameInput f;
    f.frame_seq = s.data.frame_seq;
    f.t_exposure_start_ns = s.data.t_exposure_start_ns;
    f.t_exposure_end_ns = s.data.t_exposure_end_ns;
    for (const lvt_CameraMarker& m : dds::ViewSequence(s.data.markers)) {
      if (!UsableStatus(m.status)) continue;
      f.markers.push_back({m.marker_id, m.u_normalized, m.v_normalized, m.t_sample_ns});
    }
    const std::uint64_t rejected = controller_.counters().frames_rejected;
    const std::uint64_t bad_markers = controller_.counters().markers_rejected;
    controller_.OnFrame(f);
    if (controller_.counters().frames_rejected != rejected)
      WarnBadInput("CameraFrame " + std::to_string(f.frame_seq) + " is older than one used");
    if (controller_.counters().markers_rejected != bad_markers)
      WarnBadInput("CameraFrame " + std::to_string(f.frame_seq) +
                   ": marker with non-finite or impossible u'/v' ignored");
  }
}

void MirrorControllerService::TakeMarkers3D() {
  for (const auto& s : markers_reader_.Take()) {
    if (!s.valid()) continue;
    Markers3DInput in;
    in.t_ns = s.data.t_ns;
    for (const lvt_Marker3D& m : dds::ViewSequence(s.data.markers)) {
      if (m.quality != lvt_POINT_OK) continue;
      in.markers.push_back({m.marker_id, geometry::FromArray(m.position_m), m.t_sample_ns});
    }
    const std::uint64_t bad = controller_.counters().points3d_rejected;
    controller_.OnMarkers3D(in);
    if (controller_.counters().points3d_rejected != bad)
      WarnBadInput("Markers3D " + std::to_string(s.data.seq) + ": non-finite point ignored");
  }
}

std::string MirrorControllerService::LoadCalibrationFile(const config::UnitConfig& unit) {
  if (!config_.use_calibration)
    return "calibration not used (use_calibration = false): no 3D feed-forward";
  if (unit.lvt_calibration.empty()) return "no lvt_calibration for this unit: no 3D feed-forward";
  std::error_code ec;
  if (!std::filesystem::exists(unit.lvt_calibration, ec))
    return unit.lvt_calibration.string() + " does not exist (yet): no 3D feed-forward";
  const wire::CalibrationOffer offer = calibrations_.OfferFiles(unit.id, "", unit.lvt_calibration);
  if (!offer.taken()) {
    // Not fatal: the controller points from its own frames without the 3D feed-forward.
    metrics_->bad_input["calibration"]->Increment();
    return "calibration refused (" + std::string(wire::ToString(offer.reason)) +
           "), no 3D feed-forward: " + offer.detail;
  }
  controller_.SetUnitModel(offer.data.lvt.model);
  return "LVT calibration " + unit.lvt_calibration.string();
}

void MirrorControllerService::TakeCalibrations() {
  for (const auto& s : calibration_reader_.Take(8)) {
    if (!s.valid() || !config_.use_calibration) continue;
    const wire::CalibrationOffer offer = calibrations_.OfferSample(s.data);
    if (offer.taken()) {
      controller_.SetUnitModel(offer.data.lvt.model);
    } else if (offer.refused() && wire::IsBadInput(offer.reason)) {
      metrics_->bad_input["calibration"]->Increment();
    }
  }
}

void MirrorControllerService::WriteServo(const ServoOutput& out) {
  lvt_ServoCommand c{};
  c.unit_id = config_.unit_id;
  c.seq = servo_seq_++;
  c.t_ns = controller_.now_ns();
  c.mode = out.enabled ? lvt_SERVO_VELOCITY : lvt_SERVO_DISABLED;
  c.velocity_rad_s = out.velocity_rad_s;
  c.angle_rad = controller_.state().encoder_angle_rad;
  c.max_accel_rad_s2 = out.max_accel_rad_s2;
  if (servo_writer_.Write(c).ok()) {
    metrics_->servo_commands->Increment();
  } else {
    metrics_->write_errors->Increment();
  }
}

void MirrorControllerService::PublishState(const std::vector<lvt_MirrorAngleSample>& samples) {
  const ControllerState& st = controller_.state();
  std::size_t begin = 0;
  // One state per MAX_ENCODER_SAMPLES samples: a late batch is split, never truncated.
  do {
    const std::size_t n = std::min<std::size_t>(samples.size() - begin, lvt_MAX_ENCODER_SAMPLES);
    lvt_MirrorState s{};
    s.unit_id = config_.unit_id;
    s.seq = state_seq_++;
    s.t_ns = n > 0 ? samples[begin + n - 1].t_ns : st.t_ns;
    s.encoder_angle_rad = n > 0 ? samples[begin + n - 1].encoder_angle_rad : st.encoder_angle_rad;
    s.velocity_rad_s = st.velocity_rad_s;
    s.target_angle_rad = st.target_angle_rad;
    s.mode = static_cast<lvt_MirrorMode>(static_cast<int>(st.mode));
    s.in_position = st.in_position;
    std::span<const lvt_MirrorAngleSample> chunk(samples.data() + begin, n);
    dds::BorrowSequence(s.samples, chunk);
    if (state_writer_.Write(s).ok()) {
      metrics_->states->Increment();
    } else {
      metrics_->write_errors->Increment();
    }
    begin += n;
  } while (begin < samples.size());
}

void MirrorControllerService::Step() {
  TakeCommands();
  TakeFrames();
  TakeMarkers3D();
  TakeCalibrations();
  std::size_t new_samples = 0;
  const double rad_per_count =
      2.0 * 3.14159265358979323846 / static_cast<double>(config_.limits.encoder_counts_per_rev);
  for (const auto& s : encoder_reader_.Take(512)) {
    if (!s.valid() || s.data.unit_id != config_.unit_id) continue;
    const std::uint64_t rejected = controller_.counters().encoder_rejected;
    controller_.OnEncoder(s.data.seq, s.data.t_ns, s.data.count, s.data.fault);
    if (controller_.counters().encoder_rejected != rejected) {
      WarnBadInput("EncoderSample seq " + std::to_string(s.data.seq) +
                   " does not advance the clock: ignored");
      continue;
    }
    pending_samples_.push_back({s.data.t_ns, static_cast<double>(s.data.count) * rad_per_count});
    ++new_samples;
  }
  const auto now = Clock::now();
  if (new_samples > 0) {
    if (encoder_lost_) ctx_.log().info("encoder samples are back");
    encoder_lost_ = false;
    last_encoder_wall_ = now;
    WriteServo(controller_.Update());
    if (cadence_.Due(pending_samples_.size(), pending_samples_.back().t_ns)) {
      PublishState(pending_samples_);
      pending_samples_.clear();
    }
    Trace(new_samples);
  } else if (!encoder_lost_ && controller_.counters().encoder_samples > 0 &&
             now - last_encoder_wall_ >
                 std::chrono::duration<double>(config_.params.encoder_timeout_s)) {
    encoder_lost_ = true;
    metrics_->encoder_lost->Increment();
    ctx_.log().warn("no EncoderSample for {:.0f} ms: FAULT, mirror stopped",
                    config_.params.encoder_timeout_s * 1e3);
    WriteServo(controller_.EncoderLost());
    PublishState(pending_samples_);  // the samples still held, then the fault (empty: none)
    pending_samples_.clear();
  }
  const ControllerState& st = controller_.state();
  if (st.mode != last_logged_mode_ || st.fault != last_logged_fault_) {
    // TRACK <-> SEARCH flips with every occlusion of the whole marker set: debug only.
    const bool routine = (st.mode == Mode::kTrack || st.mode == Mode::kSearch) &&
                         (last_logged_mode_ == Mode::kTrack || last_logged_mode_ == Mode::kSearch);
    ctx_.log().log(routine ? spdlog::level::debug : spdlog::level::info,
                   "mode {} -> {}{}",
                   ToString(last_logged_mode_),
                   ToString(st.mode),
                   st.fault != FaultReason::kNone ? std::string(" (") + ToString(st.fault) + ")"
                                                  : std::string());
    last_logged_mode_ = st.mode;
    last_logged_fault_ = st.fault;
    if (st.mode == Mode::kFault) {
      ctx_.SetDegraded(std::string("FAULT: ") + ToString(st.fault));
    } else if (ctx_.state() == runtime::ServiceState::kDegraded) {
      ctx_.SetRunning(std::string("mode ") + ToString(st.mode));
    }
  }
  if (now - last_metrics_sync_ > std::chrono::milliseconds(100)) {
    last_metrics_sync_ = now;
    SyncMetrics();
  }
}

void MirrorControllerService::SyncMetrics() {
  Metrics& m = *metrics_;
  const ControllerState& st = controller_.state();
  const ControllerCounters& c = controller_.counters();
  m.mode->Set(static_cast<double>(static_cast<int>(st.mode)));
  m.fault->Set(static_cast<double>(static_cast<int>(st.fault)));
  m.angle->Set(st.encoder_angle_rad);
  m.velocity_cmd->Set(st.commanded_velocity_rad_s);
  m.accel_cmd->Set(st.commanded_accel_rad_s2);
  m.pointing_error->Set(st.pointing_error_rad);
  m.markers_used->Set(st.markers_used);
  m.feedforward->Set(st.feedforward_active ? st.feedforward_rad_s : 0.0);
  m.feedforward_source->Set(static_cast<double>(static_cast<int>(st.feedforward_source)));
  m.in_position->Set(st.in_position ? 1.0 : 0.0);
  ControllerCounters& s = m.synced;
  auto add = [](prometheus::Counter* counter, std::uint64_t now, std::uint64_t& was) {
    if (now > was) counter->Increment(static_cast<double>(now - was));
    was = now;
  };
  add(m.encoder_samples, c.encoder_samples, s.encoder_samples);
  add(m.encoder_gaps, c.encoder_gaps, s.encoder_gaps);
  add(m.frames, c.frames, s.frames);
  add(m.markers3d, c.markers3d, s.markers3d);
  add(m.accepted, c.commands_accepted, s.commands_accepted);
  add(m.duplicate, c.commands_duplicate, s.commands_duplicate);
  for (const auto& [reason, count] : c.commands_refused) {
    auto it = m.refused.find(reason);
    if (it != m.refused.end()) add(it->second, count, s.commands_refused[reason]);
  }
  add(m.stale_holds, c.stale_frame_holds, s.stale_frame_holds);
  add(m.searches, c.searches, s.searches);
  add(m.reacquisitions, c.reacquisitions, s.reacquisitions);
  add(m.soft_limit, c.soft_limit_clamps, s.soft_limit_clamps);
  add(m.bad_input["encoder"], c.encoder_rejected, s.encoder_rejected);
  add(m.bad_input["frame"], c.frames_rejected, s.frames_rejected);
  add(m.bad_input["marker"], c.markers_rejected, s.markers_rejected);
  add(m.bad_input["point3d"], c.points3d_rejected, s.points3d_rejected);
}

}  // namespace lvt::mirror_controller
