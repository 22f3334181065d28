#include "lab_link.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace lvt::calibrator {
namespace {

// The CameraFrame reader keeps a few frame periods per unit: the calibrator takes every frame
// as it comes (Pump) and only needs the newest while a mirror moves.
dds::QosOptions FrameQos() {
  dds::QosOptions q;
  q.history_depth = 64;
  return q;
}

std::string UnitList(const std::vector<int>& ids) {
  std::ostringstream out;
  for (std::size_t i = 0; i < ids.size(); ++i) out << (i ? ", " : "") << ids[i];
  return out.str();
}

}  // namespace

LabLink::LabLink(runtime::ServiceContext& ctx,
                 std::vector<int> unit_ids,
                 std::set<int> structure_ids)
    : ctx_(ctx),
      unit_ids_(std::move(unit_ids)),
      structure_ids_(std::move(structure_ids)),
      mirror_command_topic_(ctx.participant()),
      mirror_state_topic_(ctx.participant()),
      rig_command_topic_(ctx.participant()),
      rig_state_topic_(ctx.participant()),
      frame_topic_(ctx.participant()),
      calibration_topic_(ctx.participant()),
      pose_topic_(ctx.participant()),
      mirror_command_writer_(ctx.participant(),
                             mirror_command_topic_,
                             dds::QosOptions{},
                             ctx.DdsEvents("MirrorCommand")),
      mirror_state_reader_(
          ctx.participant(), mirror_state_topic_, dds::QosOptions{}, ctx.DdsEvents("MirrorState")),
      rig_command_writer_(
          ctx.participant(), rig_command_topic_, dds::QosOptions{}, ctx.DdsEvents("RigCommand")),
      rig_state_reader_(
          ctx.participant(), rig_state_topic_, dds::QosOptions{}, ctx.DdsEvents("RigState")),
      frame_reader_(ctx.participant(), frame_topic_, FrameQos(), ctx.DdsEvents("CameraFrame")),
      calibration_writer_(ctx.participant(),
                          calibration_topic_,
                          dds::QosOptions{},
                          ctx.DdsEvents("UnitCalibration")),
      pose_reader_(ctx.participant(), pose_topic_, FrameQos(), ctx.DdsEvents("RigidBodyPose")) {
  for (int id : unit_ids_) units_[id];
  // Counters that start where no earlier calibrator's can be: RigState is durable and a
  // controller acts on a new seq, so a restarted calibrator must not repeat an old one.
  command_seq_ = static_cast<std::uint64_t>(runtime::LabClockNs());
  rig_seq_ = command_seq_;
}

void LabLink::Pump() {
  for (const auto& s : mirror_state_reader_.Take()) {
    if (!s.valid()) continue;
    const auto it = units_.find(s.data.unit_id);
    if (it == units_.end()) continue;
    UnitLive& u = it->second;
    u.seen_state = true;
    u.state = s.data;
    const bool there = s.data.mode == lvt_MIRROR_GOTO && s.data.in_position &&
                       std::abs(s.data.target_angle_rad - u.wanted_rad) < 1e-9;
    if (u.moving && there && u.in_position_since_ns < 0) {
      u.in_position_since_ns = s.data.t_ns;
      u.settled_at_ns = s.data.t_ns + static_cast<std::int64_t>(settle_s_ * 1e9);
    } else if (u.moving && !there && u.in_position_since_ns >= 0) {
      // It left the position it had reached (a disturbance, a re-issued command): a window
      // under way is no longer of a still mirror.
      u.in_position_since_ns = -1;
      u.settled_at_ns = -1;
      if (u.collecting && u.window.frames.frames() > 0) {
        ++restarts_;
        RestartWindow(u);
      }
    }
    if (u.collecting) {
      for (std::uint32_t k = 0; k < s.data.samples._length; ++k)
        u.encoder.emplace_back(s.data.samples._buffer[k].t_ns,
                               s.data.samples._buffer[k].encoder_angle_rad);
    }
  }
  for (const auto& s : pose_reader_.Take()) {
    if (!s.valid() || pose_body_.empty() || pose_body_ != s.data.body_name ||
        s.data.t_ns < poses_after_ns_)
      continue;
    PoseSample p;
    p.t_ns = s.data.t_ns;
    p.valid = s.data.valid;
    for (int r = 0; r < 3; ++r) {
      p.translation_m[r] = s.data.global_from_body_translation_m[r];
      for (int c = 0; c < 3; ++c) p.rotation(r, c) = s.data.global_from_body_rotation[3 * r + c];
    }
    p.rms_residual_m = s.data.rms_residual_m;
    poses_.push_back(p);
  }
  for (const auto& s : rig_state_reader_.Take()) {
    if (s.valid()) rig_states_[static_cast<int>(s.data.device)] = s.data;
  }
  for (const auto& s : frame_reader_.Take()) {
    if (!s.valid()) continue;
    const auto it = units_.find(s.data.unit_id);
    if (it == units_.end()) continue;
    UnitLive& u = it->second;
    u.seen_frame = true;
    const lvt_CameraFrame& f = s.data;
    if (!u.collecting || u.settled_at_ns < 0 || f.t_exposure_start_ns < u.settled_at_ns) continue;
    if (u.window.frames.frames() >= u.frames_wanted) continue;
    if (u.window.frames.frames() == 0) u.window_start_ns = f.t_exposure_start_ns;
    Centroid c;
    for (std::uint32_t k = 0; k < f.markers._length; ++k) {
      const lvt_CameraMarker& m = f.markers._buffer[k];
      if (m.status != lvt_MARKER_OK || !structure_ids_.count(m.marker_id)) continue;
      u.window.frames.AddMarker(m.marker_id,
                                {static_cast<double>(m.u_raw_su),
                                 static_cast<double>(m.v_raw_su),
                                 static_cast<double>(m.intensity)});
      c.su += Eigen::Vector2d(m.u_raw_su, m.v_raw_su);
      ++c.markers;
    }
    if (c.markers > 0) c.su /= c.markers;
    u.window.centroids.push_back(c);
    u.window.frames.AddFrame();
    ++frames_taken_;
    u.window_end_ns = f.t_exposure_end_ns;
  }
}

void LabLink::RestartWindow(UnitLive& u) {
  u.window = UnitWindow{};
  u.encoder.clear();
}

WaitResult LabLink::WaitUntil(const std::function<bool()>& done,
                              std::chrono::duration<double> timeout,
                              const std::function<std::string()>& waiting_for) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(timeout);
  while (true) {
    Pump();
    if (done()) return WaitResult::Ok();
    if (Clock::now() > deadline) {
      WaitResult r;
      r.ok = false;
      r.error = "no " + waiting_for() + " after " + std::to_string(timeout.count()) + " s";
      return r;
    }
    if (ctx_.WaitFor(std::chrono::milliseconds(2))) {
      WaitResult r;
      r.ok = false;
      r.stopped = true;
      r.error = "stop requested";
      return r;
    }
  }
}

WaitResult LabLink::WaitForUnits(std::chrono::duration<double> timeout) {
  // Commands are not kept for late readers: every controller and the rig must be listening
  // before the first is written.
  const WaitResult listening = WaitUntil(
      [&] {
        return mirror_command_writer_.matched_readers() >= unit_ids_.size() &&
               rig_command_writer_.matched_readers() >= 1;
      },
      timeout,
      [&] {
        return "reader of MirrorCommand on every unit (" +
               std::to_string(mirror_command_writer_.matched_readers()) + " of " +
               std::to_string(unit_ids_.size()) + ") and of RigCommand (" +
               std::to_string(rig_command_writer_.matched_readers()) +
               "; is lvt-labsim or the rig driver running?)";
      });
  if (!listening.ok) return listening;
  return WaitUntil(
      [&] {
        return std::all_of(units_.begin(), units_.end(), [](const auto& e) {
          return e.second.seen_state && e.second.seen_frame;
        });
      },
      timeout,
      [&] {
        std::vector<int> missing;
        for (const auto& [id, u] : units_)
          if (!u.seen_state || !u.seen_frame) missing.push_back(id);
        return "MirrorState and CameraFrame from unit(s) " + UnitList(missing) +
               " (are mirror-controller@N and camera-gateway@N running?)";
      });
}

double LabLink::EncoderAngle(int unit_id) const {
  return units_.at(unit_id).state.encoder_angle_rad;
}

void LabLink::Command(int unit_id, lvt_MirrorMode mode, double target_rad) {
  lvt_MirrorCommand c{};
  c.unit_id = unit_id;
  c.seq = ++command_seq_;
  c.t_ns = runtime::LabClockNs();
  c.mode = mode;
  c.target_angle_rad = target_rad;
  std::strncpy(c.issuer, "calibrator", sizeof(c.issuer) - 1);
  if (const dds::Status s = mirror_command_writer_.Write(c); !s.ok())
    ctx_.log().warn("MirrorCommand to unit {}: {}", unit_id, s.message());
}

WaitResult LabLink::MoveMirrors(const std::map<int, double>& target_rad,
                                double settle_s,
                                std::chrono::duration<double> timeout) {
  settle_s_ = settle_s;
  for (const auto& [id, target] : target_rad) {
    UnitLive& u = units_.at(id);
    u.wanted_rad = target;
    u.moving = true;
    u.in_position_since_ns = -1;
    u.settled_at_ns = -1;
    Command(id, lvt_MIRROR_GOTO, target);
  }
  return WaitUntil(
      [&] {
        for (const auto& [id, target] : target_rad) {
          const UnitLive& u = units_.at(id);
          if (u.settled_at_ns < 0 || u.state.t_ns < u.settled_at_ns) return false;
        }
        return true;
      },
      timeout,
      [&] {
        std::ostringstream out;
        out << "settled mirror at the target on unit(s)";
        for (const auto& [id, target] : target_rad) {
          const UnitLive& u = units_.at(id);
          if (u.settled_at_ns < 0 || u.state.t_ns < u.settled_at_ns)
            out << " " << id << " (target " << target << " rad, at " << u.state.encoder_angle_rad
                << ", in_position " << (u.state.in_position ? "true" : "false") << ")";
        }
        return out.str();
      });
}

void LabLink::HoldMirrors() {
  for (int id : unit_ids_) {
    units_.at(id).moving = false;
    Command(id, lvt_MIRROR_HOLD, 0.0);
  }
}

WaitResult LabLink::Rig(lvt_RigDevice device,
                        const lvt_RigCommand& command,
                        std::chrono::duration<double> timeout) {
  if (const dds::Status s = rig_command_writer_.Write(command); !s.ok()) {
    WaitResult r;
    r.ok = false;
    r.error = "RigCommand: " + s.message();
    return r;
  }
  const int key = static_cast<int>(device);
  return WaitUntil(
      [&] {
        const auto it = rig_states_.find(key);
        return it != rig_states_.end() && it->second.command_seq == command.seq &&
               it->second.in_position;
      },
      timeout,
      [&] {
        return std::string("RigState for RigCommand ") + std::to_string(command.seq) + " (" +
               (device == lvt_RIG_STRUCTURE ? "structure placement" : "rotary table") +
               "); is the virtual lab (lvt-labsim) or the rig driver running?";
      });
}

WaitResult LabLink::PlaceStructure(unsigned placement_index,
                                   std::chrono::duration<double> timeout) {
  lvt_RigCommand c{};
  c.device = lvt_RIG_STRUCTURE;
  c.seq = ++rig_seq_;
  c.t_ns = runtime::LabClockNs();
  c.placement_index = static_cast<std::uint16_t>(placement_index);
  return Rig(lvt_RIG_STRUCTURE, c, timeout);
}

WaitResult LabLink::TurnTable(double angle_rad, std::chrono::duration<double> timeout) {
  lvt_RigCommand c{};
  c.device = lvt_RIG_ROTARY_TABLE;
  c.seq = ++rig_seq_;
  c.t_ns = runtime::LabClockNs();
  c.table_angle_rad = angle_rad;
  return Rig(lvt_RIG_ROTARY_TABLE, c, timeout);
}

WaitResult LabLink::Observe(const std::vector<int>& units,
                            int frames,
                            std::map<int, UnitWindow>& out,
                            std::chrono::duration<double> timeout) {
  for (int id : units) {
    UnitLive& u = units_.at(id);
    RestartWindow(u);
    u.collecting = true;
    u.frames_wanted = frames;
  }
  const WaitResult r = WaitUntil(
      [&] {
        for (int id : units)
          if (units_.at(id).window.frames.frames() < frames) return false;
        // The MirrorStates that cover the last frame's exposure arrive just after it.
        for (int id : units)
          if (units_.at(id).state.t_ns < units_.at(id).window_end_ns) return false;
        return true;
      },
      timeout,
      [&] {
        std::ostringstream text;
        text << frames << " frames with the mirror still from unit(s)";
        for (int id : units)
          if (units_.at(id).window.frames.frames() < frames)
            text << " " << id << " (" << units_.at(id).window.frames.frames() << " so far)";
        return text.str();
      });
  for (int id : units) {
    UnitLive& u = units_.at(id);
    u.collecting = false;
    for (const auto& [t, angle] : u.encoder)
      if (t >= u.window_start_ns && t <= u.window_end_ns) u.window.frames.AddEncoderAngle(angle);
    out[id] = std::move(u.window);
    RestartWindow(u);
  }
  return r;
}

std::int64_t LabLink::settled_at_ns() const {
  std::int64_t t = 0;
  for (const auto& [id, u] : units_)
    if (u.moving) t = std::max(t, u.settled_at_ns);
  return t;
}

WaitResult LabLink::ObservePoses(const std::string& body,
                                 int count,
                                 std::vector<PoseSample>& out,
                                 std::chrono::duration<double> timeout) {
  pose_body_ = body;
  poses_after_ns_ = settled_at_ns();
  poses_.clear();
  const WaitResult r = WaitUntil([&] { return static_cast<int>(poses_.size()) >= count; },
                                 timeout,
                                 [&] {
                                   return std::to_string(count) + " RigidBodyPose samples of \"" +
                                          body + "\" (" + std::to_string(poses_.size()) +
                                          " so far; is lvt-tracker running with that " +
                                          "[[body]]?)";
                                 });
  pose_body_.clear();
  out = std::move(poses_);
  poses_.clear();
  return r;
}

void LabLink::WaitForCalibrationAcks(std::chrono::nanoseconds timeout) {
  if (const dds::Status s = calibration_writer_.WaitForAcks(timeout); !s.ok())
    ctx_.log().warn("UnitCalibration not acknowledged by every reader: {}", s.message());
}

bool LabLink::Publish(const lvt_UnitCalibration& sample, std::string& error) {
  if (const dds::Status s = calibration_writer_.Write(sample); !s.ok()) {
    error = s.message();
    return false;
  }
  return true;
}

}  // namespace lvt::calibrator
