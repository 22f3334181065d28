// The tracker's topics <-> its domain types (tracker_core.h): a CameraFrame in as a
// FrameInput, a Solution out as Markers3D and RigidBodyPose samples, a received pose back as a
// RigidTransform. Their one copy: the tracker service, the live demo's true-calibration
// tracker and the latency benchmark all convert here. No DDS entity is needed (only the
// generated types), so the conversions are tested without a participant.
//
// Why here and not in common/wire: the types are the tracker's (a services-level library),
// and common/ never links services/ (docs/architecture.md, "Wire adapters").
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "geometry/rigid_transform.h"
#include "lvt/camera.h"
#include "lvt/mirror.h"
#include "lvt/tracking.h"
#include "tracker_core.h"

namespace lvt::tracker {

// A received CameraFrame as TrackerCore takes it: the gateway's u', v' and principal distance;
// a marker is usable only with status MARKER_OK. `out.markers` is cleared and refilled, so a
// caller converting frame after frame keeps its capacity.
void FrameFromSample(const lvt_CameraFrame& sample, FrameInput& out);

// A received MirrorState as TrackerCore::AddMirrorSamples takes it: every encoder sample it
// carries, or, from a controller that sends none, the state's own angle at its time. `out` is
// cleared and refilled.
void MirrorSamplesFromState(const lvt_MirrorState& state,
                            std::vector<std::pair<std::int64_t, double>>& out);

// One Solution as the samples the tracker publishes, ready for Writer::Write. It owns the
// storage their sequences point at (dds::BorrowSequence), so it is neither copied nor moved;
// one object is reused for every solution. t_published_ns is left 0: the writer stamps it
// just before each write.
class SolutionSamples {
 public:
  SolutionSamples() = default;
  SolutionSamples(const SolutionSamples&) = delete;
  SolutionSamples& operator=(const SolutionSamples&) = delete;

  lvt_Markers3D& markers() { return markers_; }
  // One pose per body of the solution, in definition order.
  std::span<lvt_RigidBodyPose> poses() { return poses_; }

 private:
  friend void ToSamples(const Solution&, SolutionSamples&);
  lvt_Markers3D markers_{};
  std::vector<lvt_Marker3D> marker_samples_;
  std::vector<std::vector<std::int32_t>> marker_units_;
  std::vector<std::int32_t> units_used_;
  std::vector<std::int32_t> units_stale_;
  std::vector<lvt_RigidBodyPose> poses_;
  std::vector<std::vector<std::uint16_t>> body_marker_ids_;
};

// Fills `out` from `solution`. A body whose name is longer than the IDL bound is left out
// (the lab config refuses such names, so this is not reached from a checked config).
void ToSamples(const Solution& solution, SolutionSamples& out);

// A received RigidBodyPose's global_from_body transform.
geometry::RigidTransform GlobalFromBody(const lvt_RigidBodyPose& pose);

}  // namespace lvt::tracker
