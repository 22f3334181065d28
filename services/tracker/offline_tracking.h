// `lvt track` (docs/recording.md "Re-tracking a recording"): the tracker run offline, without
// DDS, on a recording's CameraFrame and MirrorState, writing Markers3D and RigidBodyPose to a
// new recording. Inputs reach TrackerCore in the order and with the reception times they
// had live (the recording's log times stand for the tracker's clock), through the same
// conversions the service uses (tracker_wire.h), so a healthy live run and `lvt track` of its
// recording give the same solutions. What the offline run cannot see is the live tracker's
// staleness judgement (deadline events, wall-clock gaps): a unit is never stale here.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace lvt::tracker {

struct OfflineTrackingOptions {
  std::filesystem::path input;
  std::filesystem::path output;
  // Calibration: unit<N>-lvt.json files in this folder (as `lvt calib lvt` and `lvt demo`
  // name them); empty = the recording's UnitCalibration messages, else the files the
  // recorded lab config names.
  std::filesystem::path calibration_dir;
  // The lab config (units, bodies, [services.tracker]); empty = the one in the recording.
  std::filesystem::path lab;
};

struct OfflineTrackingResult {
  std::string error = {};  // empty when the run completed
  std::string calibration_source = {};
  std::vector<std::string> warnings = {};
  std::uint64_t frames = 0;
  std::uint64_t mirror_states = 0;
  std::uint64_t calibrations = 0;  // calibrations taken (files and messages)
  std::uint64_t instants = 0;      // Markers3D written
  std::uint64_t poses = 0;         // RigidBodyPose written
  std::uint64_t bad_input = 0;     // as lvt_tracker_bad_input_total would count
  bool ok() const { return error.empty(); }
};

// `progress(fraction)` is called now and then with the share of input messages read.
OfflineTrackingResult TrackRecording(const OfflineTrackingOptions& options,
                                     const std::function<void(double)>& progress = {});

}  // namespace lvt::tracker
