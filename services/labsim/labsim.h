// lvt-labsim: the virtual lab (lvt::sim) on DDS (issue 4, "Service"). Publishes per unit
// CameraRaw at the frame rate and EncoderSample at the encoder rate, plus GroundTruth (every
// marker, body and mirror angle, once per frame) and RigState; obeys ServiceCommand and
// RigCommand. The lab advances in lockstep with AdvanceTo(); main.cpp paces it by the wall
// clock for the demo or runs it flat out for tests.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "dds/entities.h"
#include "dds/topics.h"
#include "sim/lab.h"

namespace lvt::labsim {

struct LabSimOptions {
  // Added to sim time to make lab-clock timestamps (CLOCK_REALTIME ns for the demo, 0 in
  // lockstep tests).
  std::int64_t clock_offset_ns = 0;
  // Per unit encoder publication rate; units not listed use 1000 Hz (>= 1 kHz, issue 4).
  std::map<int, double> encoder_rate_hz;
};

struct LabSimCounters {
  std::uint64_t frames = 0;
  std::uint64_t encoder_samples = 0;
  std::uint64_t truths = 0;
  std::uint64_t servo_commands = 0;
  std::uint64_t rig_commands = 0;
  std::uint64_t rejected_commands = 0;  // unknown unit, non-finite values, bad placement
  std::uint64_t write_errors = 0;
};

class LabSim {
 public:
  LabSim(const dds::Participant& participant, sim::LabSpec spec, LabSimOptions options);

  // Takes pending commands, advances the lab to sim time t_ns and publishes everything due:
  // each frame once its last pulse is past, encoder samples at their rate, truth per frame.
  void AdvanceTo(std::int64_t t_ns);
  // Sim time of the next thing due (an encoder latch, a frame complete, a control tick): a
  // real-time driver sleeps until then, so samples leave at their own times, not in bursts.
  std::int64_t next_event_ns() const;

  sim::Lab& lab() { return lab_; }
  const LabSimCounters& counters() const { return counters_; }
  std::int64_t now_ns() const { return lab_.now_ns(); }

  // Rig placement indices (RigCommand.placement_index): 0 .. P-1 are the lab config's
  // [[sim.calibration.placement]] entries, P .. P+41 the 42 positions of figure 6.4 (facing
  // -y), 65535 removes the structure.
  static constexpr unsigned kRemovePlacement = 65535;

 private:
  struct UnitState {
    int id = 0;
    std::int64_t frame_period_ns = 5000000;
    std::int64_t next_frame_ns = 0;      // start (first pulse) of the unit's next frame
    std::int64_t next_frame_due_ns = 0;  // ... and when its last pulse is past
    std::int64_t encoder_period_ns = 1000000;
    std::int64_t next_encoder_ns = 0;
    std::uint64_t frame_seq = 0;
    std::uint64_t encoder_seq = 0;
    // The drive's own handling of ServoCommand: mode, set points and the acceleration limit
    // it must respect (mirror.idl), applied every control tick.
    int mode = 0;  // lvt_ServoMode
    double velocity_rad_s = 0.0;
    double angle_rad = 0.0;
    double max_accel_rad_s2 = 0.0;
    double applied_velocity_rad_s = 0.0;
  };

  void TakeCommands();
  void ControlTick(double dt_s);
  // One unit's frame as captured: its per-pulse truth feeds GroundTruth.
  struct FrameView {
    int unit_id = 0;
    std::uint64_t frame_seq = 0;
    std::vector<sim::SampleTruth> samples;
  };
  FrameView PublishFrame(UnitState& unit, std::int64_t frame_start_ns);
  void PublishEncoder(UnitState& unit, std::int64_t t_ns);
  void PublishTruth(std::int64_t t_ns, const std::vector<FrameView>& views);
  void PublishRigState(int device, int unit_id, std::uint64_t seq);

  sim::Lab lab_;
  LabSimOptions options_;
  std::vector<UnitState> units_;
  dds::Topic<lvt_CameraRaw> camera_topic_;
  dds::Topic<lvt_EncoderSample> encoder_topic_;
  dds::Topic<lvt_GroundTruth> truth_topic_;
  dds::Topic<lvt_RigState> rig_state_topic_;
  dds::Topic<lvt_ServoCommand> servo_topic_;
  dds::Topic<lvt_RigCommand> rig_command_topic_;
  dds::Writer<lvt_CameraRaw> camera_writer_;
  dds::Writer<lvt_EncoderSample> encoder_writer_;
  dds::Writer<lvt_GroundTruth> truth_writer_;
  dds::Writer<lvt_RigState> rig_state_writer_;
  dds::Reader<lvt_ServoCommand> servo_reader_;
  dds::Reader<lvt_RigCommand> rig_command_reader_;
  LabSimCounters counters_;
  std::int64_t next_control_ns_ = 0;
  std::uint64_t truth_seq_ = 0;
  double table_angle_rad_ = 0.0;
  unsigned placement_index_ = kRemovePlacement;
  Eigen::Vector2d plotter_position_m_ = Eigen::Vector2d::Zero();
};

}  // namespace lvt::labsim
