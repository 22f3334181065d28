#include "true_tracker.h"

#include "dds/sample_util.h"
#include "evaluation/true_unit_model.h"
#include "tracker_options.h"
#include "tracker_wire.h"

namespace lvt::cli {

tracker::FrameInput TrueCalibrationInput(const lvt_CameraFrame& frame,
                                         const sim::SelspotSensor& sensor) {
  tracker::FrameInput f;
  tracker::FrameFromSample(frame, f);
  f.principal_distance_su = sensor.spec().principal_distance_su;
  const auto markers = dds::ViewSequence(frame.markers);
  for (std::size_t i = 0; i < f.markers.size(); ++i) {
    f.markers[i].normalized =
        sensor.TrueNormalized(Eigen::Vector2d(markers[i].u_raw_su, markers[i].v_raw_su));
  }
  return f;
}

std::unique_ptr<tracker::TrackerCore> MakeTrueTracker(const config::LabConfig& run_lab,
                                                      const sim::Lab& truth_lab,
                                                      std::string& error) {
  std::vector<config::ConfigError> errors;
  const tracker::TrackerServiceOptions options =
      tracker::LoadTrackerServiceOptions(run_lab, errors);
  if (!errors.empty()) {
    error = errors.front().ToString();
    return nullptr;
  }
  auto core = std::make_unique<tracker::TrackerCore>(options.core, tracker::BodiesOf(run_lab));
  config::LabConfig sim_frame_lab = run_lab;
  sim_frame_lab.floor_frame.reset();
  core->SetReflectionModel(tracker::ReflectionModelOf(sim_frame_lab));
  for (int id : truth_lab.unit_ids())
    core->SetCalibration(id, evaluation::TrueUnitModel(truth_lab, id), 1);
  return core;
}

}  // namespace lvt::cli
