// The virtual lab's true-calibration tracker, in an `lvt` command's own process (`lvt demo`,
// `lvt verify`): the same CameraFrames and MirrorStates the live tracker gets, solved with the
// tracker service's own [services.tracker] options but the virtual lab's TRUE unit models and
// sensors. Only the calibration differs, so a figure against it says what the calibration
// costs.
#pragma once

#include <memory>
#include <string>

#include "config/lab_config.h"
#include "dds/topics.h"
#include "sim/lab.h"
#include "tracker_core.h"

namespace lvt::cli {

// The tracker's input for a CameraFrame, normalised with the sensor's TRUE model (its true
// distortion removed from the raw SU): the same detections the services used.
tracker::FrameInput TrueCalibrationInput(const lvt_CameraFrame& frame,
                                         const sim::SelspotSensor& sensor);

// A TrackerCore with `run_lab`'s [services.tracker] options and [[body]]s, the reflection
// survey in the virtual lab's frame (the survey's own floor frame) and every unit of
// `truth_lab` at its true model. Null with `error` when the options are refused.
std::unique_ptr<tracker::TrackerCore> MakeTrueTracker(const config::LabConfig& run_lab,
                                                      const sim::Lab& truth_lab,
                                                      std::string& error);

}  // namespace lvt::cli
