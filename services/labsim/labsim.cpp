#include "labsim.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>

#include "dds/sample_util.h"
#include "geometry/row_major.h"

namespace lvt::labsim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::int64_t kControlTickNs = 1000000;  // the drive's 1 kHz command handling

}  // namespace

LabSim::LabSim(const dds::Participant& participant, sim::LabSpec spec, LabSimOptions options)
    : lab_(std::move(spec)),
      options_(std::move(options)),
      camera_topic_(participant),
      encoder_topic_(participant),
      truth_topic_(participant),
      rig_state_topic_(participant),
      servo_topic_(participant),
      rig_command_topic_(participant),
      camera_writer_(participant, camera_topic_),
      encoder_writer_(participant, encoder_topic_),
      truth_writer_(participant, truth_topic_),
      rig_state_writer_(participant, rig_state_topic_),
      servo_reader_(participant, servo_topic_),
      rig_command_reader_(participant, rig_command_topic_) {
  for (int id : lab_.unit_ids()) {
    UnitState unit;
    unit.id = id;
    unit.frame_period_ns = lab_.frame_period_ns(id);
    const auto rate = options_.encoder_rate_hz.find(id);
    const double hz =
        rate != options_.encoder_rate_hz.end() && rate->second > 0.0 ? rate->second : 1000.0;
    unit.encoder_period_ns = static_cast<std::int64_t>(std::llround(1e9 / hz));
    unit.next_frame_due_ns = lab_.FrameExposureEndNs(unit.next_frame_ns);
    units_.push_back(unit);
  }
}

void LabSim::TakeCommands() {
  for (const auto& sample : servo_reader_.Take()) {
    if (!sample.valid()) continue;
    const lvt_ServoCommand& c = sample.data;
    auto it = std::find_if(
        units_.begin(), units_.end(), [&](const UnitState& u) { return u.id == c.unit_id; });
    if (it == units_.end() || !std::isfinite(c.velocity_rad_s) || !std::isfinite(c.angle_rad) ||
        !std::isfinite(c.max_accel_rad_s2)) {
      ++counters_.rejected_commands;
      continue;
    }
    it->mode = static_cast<int>(c.mode);
    it->velocity_rad_s = c.velocity_rad_s;
    it->angle_rad = c.angle_rad;
    it->max_accel_rad_s2 = std::max(0.0, c.max_accel_rad_s2);
    ++counters_.servo_commands;
  }
  for (const auto& sample : rig_command_reader_.Take()) {
    if (!sample.valid()) continue;
    const lvt_RigCommand& c = sample.data;
    bool ok = true;
    switch (c.device) {
      case lvt_RIG_ROTARY_TABLE: {
        if (!std::isfinite(c.table_angle_rad)) {
          ok = false;
          break;
        }
        const double steps = static_cast<double>(lab_.spec().structure.table_steps_per_rev);
        lab_.SetTableStep(
            static_cast<std::int64_t>(std::llround(c.table_angle_rad / (2.0 * kPi) * steps)));
        table_angle_rad_ = c.table_angle_rad;
        break;
      }
      case lvt_RIG_STRUCTURE: {
        const auto& placements = lab_.spec().calibration.placements;
        const auto& positions = lab_.spec().static_positions_m;
        const unsigned index = c.placement_index;
        if (index == kRemovePlacement) {
          lab_.RemoveStructure();
        } else if (index < placements.size()) {
          lab_.PlaceStructure(placements[index].position_m, placements[index].yaw_rad);
        } else if (index - placements.size() < positions.size()) {
          lab_.PlaceStructure(positions[index - placements.size()], -0.5 * kPi);
        } else {
          ok = false;
          break;
        }
        placement_index_ = index;
        break;
      }
      case lvt_RIG_PLOTTER: {
        if (!lab_.has_unit(c.unit_id) || !std::isfinite(c.plotter_position_m[0]) ||
            !std::isfinite(c.plotter_position_m[1])) {
          ok = false;
          break;
        }
        lab_.MountPlotter(c.unit_id, 0);
        plotter_position_m_ = {c.plotter_position_m[0], c.plotter_position_m[1]};
        lab_.MovePlotter(plotter_position_m_);
        break;
      }
      default:
        ok = false;
    }
    if (!ok) {
      ++counters_.rejected_commands;
      continue;
    }
    ++counters_.rig_commands;
    PublishRigState(static_cast<int>(c.device), c.unit_id, c.seq);
  }
}

void LabSim::ControlTick(double dt_s) {
  for (UnitState& u : units_) {
    const sim::MirrorUnit& unit = lab_.unit(u.id);
    double wanted = 0.0;
    if (u.mode == lvt_SERVO_VELOCITY) {
      wanted = u.velocity_rad_s;
    } else if (u.mode == lvt_SERVO_POSITION) {
      // The drive's own position loop: proportional on the encoder, braking curve sqrt(2 a e).
      const auto& e = unit.spec().encoder;
      const double measured = 2.0 * kPi *
                              static_cast<double>(lab_.ReadEncoder(u.id, lab_.now_ns()).count) /
                              static_cast<double>(e.counts_per_rev);
      const double error = u.angle_rad - measured;
      const double a = u.max_accel_rad_s2 > 0.0 ? u.max_accel_rad_s2 : 25.0;
      wanted = std::copysign(std::min(std::sqrt(2.0 * a * std::abs(error)), 30.0 * std::abs(error)),
                             error);
    }
    wanted =
        std::clamp(wanted, -unit.spec().servo.max_speed_rad_s, unit.spec().servo.max_speed_rad_s);
    if (u.max_accel_rad_s2 > 0.0) {
      const double step = u.max_accel_rad_s2 * dt_s;
      wanted = std::clamp(wanted, u.applied_velocity_rad_s - step, u.applied_velocity_rad_s + step);
    }
    u.applied_velocity_rad_s = wanted;
    lab_.CommandServoVelocity(u.id, wanted);
  }
}

void LabSim::AdvanceTo(std::int64_t t_ns) {
  TakeCommands();
  // A rig command may have changed the LEDs lit, and with them when the next frames end.
  for (UnitState& u : units_) u.next_frame_due_ns = lab_.FrameExposureEndNs(u.next_frame_ns);
  std::map<std::int64_t, std::vector<FrameView>> views;  // frame start -> what each unit saw
  while (lab_.now_ns() < t_ns) {
    const std::int64_t next = std::min(t_ns, next_event_ns());
    if (next > lab_.now_ns()) lab_.Step(next);
    if (lab_.now_ns() >= next_control_ns_) {
      ControlTick(static_cast<double>(kControlTickNs) * 1e-9);
      next_control_ns_ += kControlTickNs;
    }
    for (UnitState& u : units_) {
      while (u.next_encoder_ns <= lab_.now_ns()) {
        PublishEncoder(u, u.next_encoder_ns);
        u.next_encoder_ns += u.encoder_period_ns;
      }
      // A frame leaves once its last pulse is past, as a SELSPOT frame is complete then. The
      // due time is checked again before the capture, which needs every pulse simulated.
      while (u.next_frame_due_ns <= lab_.now_ns()) {
        const std::int64_t due = lab_.FrameExposureEndNs(u.next_frame_ns);
        if (due > lab_.now_ns()) {
          u.next_frame_due_ns = due;
          break;
        }
        views[u.next_frame_ns].push_back(PublishFrame(u, u.next_frame_ns));
        u.next_frame_ns += u.frame_period_ns;
        u.next_frame_due_ns = lab_.FrameExposureEndNs(u.next_frame_ns);
      }
    }
    // Truth once per frame of the first unit, after every unit's frame of that instant, so it
    // can say what each camera saw (units at other rates are in the truth of their own
    // instants only when these coincide).
    for (const auto& [frame_start_ns, frame_views] : views) {
      if (std::any_of(frame_views.begin(), frame_views.end(), [&](const FrameView& v) {
            return v.unit_id == units_.front().id;
          })) {
        PublishTruth(frame_start_ns, frame_views);
      }
    }
    views.clear();
  }
}

std::int64_t LabSim::next_event_ns() const {
  std::int64_t next = next_control_ns_;
  for (const UnitState& u : units_) next = std::min({next, u.next_frame_due_ns, u.next_encoder_ns});
  return next;
}

LabSim::FrameView LabSim::PublishFrame(UnitState& unit, std::int64_t frame_start_ns) {
  FrameView view;
  view.unit_id = unit.id;
  view.frame_seq = unit.frame_seq;
  const sim::CameraFrame frame = lab_.CaptureFrame(unit.id, frame_start_ns, &view.samples);
  const std::vector<sim::SampleTruth>& samples = view.samples;
  std::vector<lvt_RawMarker> markers;
  std::size_t next_point = 0;
  for (const sim::SampleTruth& s : samples) {
    if (markers.size() >= lvt_MAX_MARKERS) break;
    lvt_RawMarker m{};
    m.marker_id = static_cast<std::uint16_t>(s.marker_id);
    m.t_sample_ns = s.sample_time_ns + options_.clock_offset_ns;
    if (s.detected && next_point < frame.points.size() &&
        frame.points[next_point].marker_id == s.marker_id) {
      const sim::RawPoint& p = frame.points[next_point++];
      m.u_su = static_cast<std::uint16_t>(p.u_su);
      m.v_su = static_cast<std::uint16_t>(p.v_su);
      m.intensity = static_cast<std::uint8_t>(p.intensity);
      m.detected = true;
    }
    markers.push_back(m);
  }
  lvt_CameraRaw raw{};
  raw.unit_id = unit.id;
  raw.frame_seq = unit.frame_seq++;
  raw.t_exposure_start_ns = frame_start_ns + options_.clock_offset_ns;
  raw.t_exposure_end_ns = frame_start_ns +
                          static_cast<std::int64_t>(samples.size()) * lab_.pulse_period_ns() +
                          options_.clock_offset_ns;
  dds::BorrowSequence(raw.markers, std::span<lvt_RawMarker>(markers));
  if (!camera_writer_.Write(raw).ok()) ++counters_.write_errors;
  ++counters_.frames;
  return view;
}

void LabSim::PublishEncoder(UnitState& unit, std::int64_t t_ns) {
  lvt_EncoderSample sample{};
  sample.unit_id = unit.id;
  sample.seq = unit.encoder_seq++;
  sample.t_ns = t_ns + options_.clock_offset_ns;
  sample.count = lab_.ReadEncoder(unit.id, t_ns).count;
  sample.fault = false;
  if (!encoder_writer_.Write(sample).ok()) ++counters_.write_errors;
  ++counters_.encoder_samples;
}

void LabSim::PublishTruth(std::int64_t t_ns, const std::vector<FrameView>& views) {
  const sim::GroundTruth truth = lab_.Truth(t_ns);
  // Each marker where it was at its own pulse (a foot at 5 m/s moves 14 mm in one frame of
  // 28 pulses), from the pulse schedule of the first unit's frame.
  std::vector<lvt_TruthMarker> markers;
  // The caller publishes truth only for instants that have a frame of the first unit.
  const FrameView& first = *std::find_if(views.begin(), views.end(), [&](const FrameView& v) {
    return v.unit_id == units_.front().id;
  });
  for (const sim::SampleTruth& sample : first.samples) {
    if (markers.size() >= lvt_MAX_MARKERS) break;
    for (const sim::MarkerTruth& m : lab_.Truth(sample.sample_time_ns).markers) {
      if (m.marker_id != sample.marker_id) continue;
      lvt_TruthMarker t{};
      t.marker_id = static_cast<std::uint16_t>(m.marker_id);
      t.lit = true;
      t.t_sample_ns = sample.sample_time_ns + options_.clock_offset_ns;
      geometry::ToArray(m.position_m, t.position_m);
      markers.push_back(t);
    }
  }
  // What each camera saw, by light path (the accuracy report splits on it).
  std::vector<std::vector<std::uint16_t>> direct(views.size()), reflected(views.size()),
      out_of_field(views.size());
  std::vector<lvt_TruthView> truth_views;
  for (std::size_t i = 0; i < views.size() && i < lvt_MAX_UNITS; ++i) {
    for (const sim::SampleTruth& sample : views[i].samples) {
      if (sample.in_reach && !sample.direct_path_visible)
        out_of_field[i].push_back(static_cast<std::uint16_t>(sample.marker_id));
      if (!sample.detected) continue;
      const auto id = static_cast<std::uint16_t>(sample.marker_id);
      if (sample.direct_path_visible) direct[i].push_back(id);
      if (sample.reflections > 0) reflected[i].push_back(id);
    }
    lvt_TruthView v{};
    v.unit_id = views[i].unit_id;
    v.frame_seq = views[i].frame_seq;
    dds::BorrowSequence(v.direct_marker_ids, std::span<std::uint16_t>(direct[i]));
    dds::BorrowSequence(v.reflected_marker_ids, std::span<std::uint16_t>(reflected[i]));
    dds::BorrowSequence(v.out_of_field_marker_ids, std::span<std::uint16_t>(out_of_field[i]));
    truth_views.push_back(v);
  }
  std::vector<lvt_TruthBody> bodies;
  for (const sim::BodyPose& b : truth.bodies) {
    if (bodies.size() >= lvt_MAX_BODIES) break;
    lvt_TruthBody t{};
    if (!dds::SetString(t.body_name, b.name).ok()) continue;
    geometry::ToRowMajor(b.global_from_body_rotation, t.global_from_body_rotation);
    geometry::ToArray(b.global_from_body_translation_m, t.global_from_body_translation_m);
    bodies.push_back(t);
  }
  std::vector<lvt_TruthMirror> mirrors;
  for (const sim::MirrorTruth& m : truth.mirrors) {
    if (mirrors.size() >= lvt_MAX_UNITS) break;
    lvt_TruthMirror t{};
    t.unit_id = m.unit_id;
    t.angle_rad = m.angle_rad;
    const auto& e = lab_.unit(m.unit_id).spec().encoder;
    t.encoder_angle_rad = 2.0 * kPi * static_cast<double>(lab_.ReadEncoder(m.unit_id, t_ns).count) /
                          static_cast<double>(e.counts_per_rev);
    mirrors.push_back(t);
  }
  lvt_GroundTruth sample{};
  sample.seq = truth_seq_++;
  sample.t_ns = t_ns + options_.clock_offset_ns;
  dds::BorrowSequence(sample.markers, std::span<lvt_TruthMarker>(markers));
  dds::BorrowSequence(sample.bodies, std::span<lvt_TruthBody>(bodies));
  dds::BorrowSequence(sample.mirrors, std::span<lvt_TruthMirror>(mirrors));
  dds::BorrowSequence(sample.views, std::span<lvt_TruthView>(truth_views));
  if (!truth_writer_.Write(sample).ok()) ++counters_.write_errors;
  ++counters_.truths;
}

void LabSim::PublishRigState(int device, int unit_id, std::uint64_t seq) {
  lvt_RigState state{};
  state.device = static_cast<lvt_RigDevice>(device);
  state.unit_id = unit_id;
  state.command_seq = seq;
  state.t_ns = lab_.now_ns() + options_.clock_offset_ns;
  state.in_position = true;  // the virtual rig moves instantly
  state.table_angle_rad = table_angle_rad_;
  state.placement_index = static_cast<std::uint16_t>(placement_index_);
  state.plotter_position_m[0] = plotter_position_m_.x();
  state.plotter_position_m[1] = plotter_position_m_.y();
  if (!rig_state_writer_.Write(state).ok()) ++counters_.write_errors;
}

}  // namespace lvt::labsim
