// `lvt verify`'s own watch of the virtual lab while the calibrator runs a verify plan
// (docs/calibrator.md, "Verification"): the true marker positions (GroundTruth) and the same
// CameraFrames and MirrorStates the tracker gets, solved again with the true calibration
// (true_tracker.h). Kept by lab time, so each position's window can be cut from them after
// the run.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "geometry/rigid_transform.h"
#include "sim/lab.h"
#include "tracker_core.h"

namespace lvt::cli {

// The structure's true LED positions over a span of lab time in which they did not move (one
// placement): a placement's ~600 GroundTruth samples are kept as one.
struct TruthSpan {
  std::int64_t t_first_ns = 0;
  std::int64_t t_last_ns = 0;
  std::map<int, Eigen::Vector3d> markers;  // sim frame
};

struct PoseAt {
  std::int64_t t_ns = 0;
  geometry::RigidTransform global_from_body;
};

class VerifyMonitor {
 public:
  VerifyMonitor(int domain,
                const std::string& cyclonedds_profile,
                const sim::Lab& truth_lab,
                tracker::TrackerCore& true_tracker,
                std::string body,
                std::set<int> body_marker_ids);
  ~VerifyMonitor();
  void Poll();
  void Flush();

  const std::vector<TruthSpan>& truth() const { return truth_; }
  // The span that covers most of [t0, t1]; null when none overlaps it.
  const TruthSpan* TruthDuring(std::int64_t t0_ns, std::int64_t t1_ns) const;
  // Valid true-calibration poses of the body.
  const std::vector<PoseAt>& true_poses() const { return true_poses_; }

 private:
  struct Readers;
  void Keep(const std::vector<tracker::Solution>& solutions);

  const sim::Lab& truth_lab_;
  tracker::TrackerCore& true_tracker_;
  std::string body_;
  std::set<int> ids_;
  std::unique_ptr<Readers> readers_;
  std::vector<TruthSpan> truth_;
  std::vector<PoseAt> true_poses_;
};

}  // namespace lvt::cli
