// The calibrator's side of the lab on DDS (docs/calibrator.md): orders to the mirrors
// (MirrorCommand GOTO/HOLD) and to the rig (RigCommand), their states (MirrorState, RigState),
// the units' CameraFrames gathered into observations, and the UnitCalibration it publishes.
// Every wait polls the readers and gives up after a timeout, naming what it waited for.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "dds/entities.h"
#include "dds/topics.h"
#include "observation.h"
#include "runtime/service.h"

namespace lvt::calibrator {

// What a wait ended with; `error` names the unit or device that did not arrive.
struct WaitResult {
  bool ok = true;
  bool stopped = false;  // the service was asked to stop
  std::string error;
  static WaitResult Ok() { return {}; }
};

// One of the tracker's RigidBodyPose samples of the body being verified.
struct PoseSample {
  std::int64_t t_ns = 0;
  bool valid = false;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  double rms_residual_m = 0.0;
};

// One unit's frames of one observation, after the mirror settled.
struct UnitWindow {
  ObservationAccumulator frames;
  std::vector<Centroid> centroids;  // per frame, of the tracked marker set
};

class LabLink {
 public:
  LabLink(runtime::ServiceContext& ctx, std::vector<int> unit_ids, std::set<int> structure_ids);

  // Until every unit's MirrorState and CameraFrame have been seen.
  WaitResult WaitForUnits(std::chrono::duration<double> timeout);
  double EncoderAngle(int unit_id) const;  // newest, rad

  // GOTO each listed unit's mirror and wait until every one is in position, plus `settle_s` of
  // lab time.
  WaitResult MoveMirrors(const std::map<int, double>& target_rad,
                         double settle_s,
                         std::chrono::duration<double> timeout);
  void HoldMirrors();

  // RigCommand to the structure (placement index) or the rotary table, then until RigState
  // echoes it in position.
  WaitResult PlaceStructure(unsigned placement_index, std::chrono::duration<double> timeout);
  WaitResult TurnTable(double angle_rad, std::chrono::duration<double> timeout);

  // `frames` frames of each listed unit whose exposure began after its mirror settled, with
  // the encoder angles of that window. A unit whose mirror leaves in_position meanwhile starts
  // its window again (counted in restarts()).
  WaitResult Observe(const std::vector<int>& units,
                     int frames,
                     std::map<int, UnitWindow>& out,
                     std::chrono::duration<double> timeout);

  // `count` RigidBodyPose samples of `body` (valid or not) of instants after every unit's
  // mirror settled (the last MoveMirrors).
  WaitResult ObservePoses(const std::string& body,
                          int count,
                          std::vector<PoseSample>& out,
                          std::chrono::duration<double> timeout);
  // Lab time by which every mirror of the last MoveMirrors had settled.
  std::int64_t settled_at_ns() const;

  // Publishes (TRANSIENT_LOCAL, keyed by unit): services running now and started later get it
  // while this process lives.
  bool Publish(const lvt_UnitCalibration& sample, std::string& error);
  // Until every matched reader acknowledged the published samples (or the timeout).
  void WaitForCalibrationAcks(std::chrono::nanoseconds timeout);

  std::uint64_t restarts() const { return restarts_; }
  std::uint64_t frames_taken() const { return frames_taken_; }

 private:
  struct UnitLive {
    bool seen_state = false;
    bool seen_frame = false;
    lvt_MirrorState state{};  // newest (samples not kept)
    double wanted_rad = 0.0;
    bool moving = false;                     // a GOTO not yet settled
    std::int64_t in_position_since_ns = -1;  // lab time of the first in_position state
    std::int64_t settled_at_ns = -1;         // in_position_since + settle
    // Observe(): collecting, and what has been gathered.
    bool collecting = false;
    int frames_wanted = 0;
    std::int64_t window_start_ns = 0;
    std::int64_t window_end_ns = 0;
    UnitWindow window;
    std::vector<std::pair<std::int64_t, double>> encoder;  // (t, angle) during the window
  };
  using Clock = std::chrono::steady_clock;

  // Takes everything pending from the readers and updates the units.
  void Pump();
  WaitResult WaitUntil(const std::function<bool()>& done,
                       std::chrono::duration<double> timeout,
                       const std::function<std::string()>& waiting_for);
  WaitResult Rig(lvt_RigDevice device,
                 const lvt_RigCommand& command,
                 std::chrono::duration<double> timeout);
  void RestartWindow(UnitLive& u);
  void Command(int unit_id, lvt_MirrorMode mode, double target_rad);

  runtime::ServiceContext& ctx_;
  std::vector<int> unit_ids_;
  std::set<int> structure_ids_;
  std::map<int, UnitLive> units_;
  double settle_s_ = 0.0;
  dds::Topic<lvt_MirrorCommand> mirror_command_topic_;
  dds::Topic<lvt_MirrorState> mirror_state_topic_;
  dds::Topic<lvt_RigCommand> rig_command_topic_;
  dds::Topic<lvt_RigState> rig_state_topic_;
  dds::Topic<lvt_CameraFrame> frame_topic_;
  dds::Topic<lvt_UnitCalibration> calibration_topic_;
  dds::Topic<lvt_RigidBodyPose> pose_topic_;
  dds::Writer<lvt_MirrorCommand> mirror_command_writer_;
  dds::Reader<lvt_MirrorState> mirror_state_reader_;
  dds::Writer<lvt_RigCommand> rig_command_writer_;
  dds::Reader<lvt_RigState> rig_state_reader_;
  dds::Reader<lvt_CameraFrame> frame_reader_;
  dds::Writer<lvt_UnitCalibration> calibration_writer_;
  dds::Reader<lvt_RigidBodyPose> pose_reader_;
  // ObservePoses(): the body watched and what has come (empty name: not watching).
  std::string pose_body_;
  std::int64_t poses_after_ns_ = 0;
  std::vector<PoseSample> poses_;
  std::map<int, lvt_RigState> rig_states_;  // by device
  std::uint64_t command_seq_ = 0;
  std::uint64_t rig_seq_ = 0;
  std::uint64_t restarts_ = 0;
  std::uint64_t frames_taken_ = 0;
};

}  // namespace lvt::calibrator
