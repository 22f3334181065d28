// The tracker's options (docs/tracker.md "[services.tracker] keys"), read without DDS: the
// service, the live demo's in-process tracker and `lvt check-config` read the same keys with
// the same checks.
#pragma once

#include <vector>

#include "calibration/floor_plane.h"
#include "config/config_error.h"
#include "config/lab_config.h"
#include "photogrammetry/reflections.h"
#include "tracker_core.h"
#include "wire/calibration_feed.h"

namespace lvt::tracker {

struct TrackerServiceOptions {
  TrackerOptions core;
  // A unit whose last frame is older than this many of its frame periods is stale (a
  // backstop to the DEADLINE event, per unit at its own rate).
  double stale_after_periods = 2.0;
  // How often a summary line is logged, s.
  double summary_period_s = 5.0;
};

// [services.tracker] keys (docs/tracker.md lists them); problems are appended to `errors`,
// each naming the file and key. Unknown keys are refused.
TrackerServiceOptions LoadTrackerServiceOptions(const config::LabConfig& lab,
                                                std::vector<config::ConfigError>& errors);

// Every problem of [services.tracker], as the tracker would refuse it at start.
std::vector<config::ConfigError> CheckTrackerConfig(const config::LabConfig& lab);

// The lab's [[body]] definitions as TrackerCore takes them.
std::vector<BodyDefinition> BodiesOf(const config::LabConfig& lab);

// The floor frame of the [[surface]] survey from the tracker's global frame ([lab.floor_frame];
// identity when absent).
geometry::RigidTransform FloorFromGlobal(const config::LabConfig& lab);

// The survey's floor frame with the floor's tilt the LVT calibration's placements measured
// (calibration/floor_plane.h) and the global origin's height above the mean floor: the lab's
// hand-measured post height at the first placement plus how far that post top stood above the
// placements' plane. `surveyed` as it is when the fit failed.
config::FloorFrameConfig WithMeasuredFloor(config::FloorFrameConfig surveyed,
                                           const calibration::FloorPlaneFit& fit);

// The lab's [[surface]] survey as the reflection model takes it (reflectors and baffles), in
// the tracker's global frame.
photogrammetry::ReflectionModel ReflectionModelOf(const config::LabConfig& lab);

// The calibration feed of a tracker of `lab` (every [[unit]]; metrics lvt_tracker_...): the
// service and `lvt track` take calibrations by the same rules.
wire::CalibrationFeedSetup TrackerCalibrationFeedSetup(const config::LabConfig& lab);

}  // namespace lvt::tracker
