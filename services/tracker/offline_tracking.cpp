#include "offline_tracking.h"

#include <prometheus/registry.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <optional>

#include "config/lab_config.h"
#include "dds/cdr.h"
#include "dds/topics.h"
#include "recording/conventions.h"
#include "recording/recording_file.h"
#include "recording/recording_writer.h"
#include "tracker_core.h"
#include "tracker_options.h"
#include "tracker_wire.h"
#include "wire/calibration_feed.h"

namespace lvt::tracker {
namespace {

namespace fs = std::filesystem;

// The lab the run was made with: --lab, else the text the recorder stored. Relative paths in
// the stored text resolve against the folder of the file it was read from.
std::optional<config::LabConfig> LoadLab(const OfflineTrackingOptions& options,
                                         const recording::RecordingFile& file,
                                         std::string& error) {
  config::ConfigResult loaded;
  if (!options.lab.empty()) {
    loaded = config::LoadLabConfig(options.lab);
  } else {
    const std::string text = file.LabConfigText();
    if (text.empty()) {
      error = options.input.string() +
              ": the recording holds no lab config (metadata lvt.lab_config): give --lab LAB.toml";
      return std::nullopt;
    }
    fs::path folder;
    if (const mcap::StringMap* session = file.FindMetadata(recording::kSessionMetadata)) {
      const auto path = session->find("lab_config");
      if (path != session->end()) folder = fs::path(path->second).parent_path();
    }
    loaded = config::ParseLabConfig(text, options.input.string() + " (lvt.lab_config)", folder);
  }
  if (!loaded.usable()) {
    error = loaded.ErrorText();
    return std::nullopt;
  }
  return std::move(*loaded.config);
}

class OfflineRun {
 public:
  OfflineRun(const config::LabConfig& lab,
             const TrackerOptions& options,
             recording::RecordingWriter& out,
             bool use_recorded_calibrations,
             OfflineTrackingResult& result)
      : lab_(lab),
        core_(options, BodiesOf(lab)),
        out_(out),
        use_recorded_calibrations_(use_recorded_calibrations),
        result_(result),
        log_(std::make_shared<spdlog::logger>("lvt track",
                                              std::make_shared<spdlog::sinks::stderr_sink_mt>())),
        feed_(TrackerCalibrationFeedSetup(lab), *log_, registry_) {
    core_.SetReflectionModel(ReflectionModelOf(lab));
  }

  TrackerCore& core() { return core_; }

  // Every unit's LVT calibration from files (`folder`/unit<N>-lvt.json, or the lab's own
  // paths) through the service's feed, as version 1. False with result.error when one is
  // missing or refused: offline there is no UnitCalibration to wait for.
  bool CalibrateFromFiles(const fs::path& folder) {
    for (const config::UnitConfig& unit : lab_.units) {
      const fs::path lvt = folder.empty()
                               ? unit.lvt_calibration
                               : folder / ("unit" + std::to_string(unit.id) + "-lvt.json");
      if (lvt.empty()) {
        result_.warnings.push_back("unit " + std::to_string(unit.id) + ": no LVT calibration file");
        continue;
      }
      const wire::CalibrationOffer offer = feed_.OfferFiles(unit.id, "", lvt);
      if (!offer.taken() || !Use(offer.data)) {
        result_.error = lvt.string() + ": " +
                        (offer.refused() ? offer.detail : "the tracker refuses its model");
        return false;
      }
    }
    return true;
  }

  bool Take(const recording::RecordedTopic& topic, const mcap::MessageView& m) {
    if (topic.topic == dds::TopicTraits<lvt_CameraFrame>::kName) {
      if (!frame_.Decode(m.data).ok()) return Bad();
      if (lab_.FindUnit(frame_.get().unit_id) == nullptr) return Bad();
      FrameFromSample(frame_.get(), frame_input_);
      core_.AddFrame(frame_input_, static_cast<std::int64_t>(m.log_time_ns));
      ++result_.frames;
    } else if (topic.topic == dds::TopicTraits<lvt_MirrorState>::kName) {
      if (!mirror_.Decode(m.data).ok()) return Bad();
      if (lab_.FindUnit(mirror_.get().unit_id) == nullptr) return Bad();
      MirrorSamplesFromState(mirror_.get(), mirror_samples_);
      core_.AddMirrorSamples(mirror_.get().unit_id, mirror_samples_);
      ++result_.mirror_states;
    } else if (use_recorded_calibrations_) {
      if (!calibration_.Decode(m.data).ok()) return Bad();
      TakeCalibration(calibration_.get());
    }
    return Publish(core_.Poll(static_cast<std::int64_t>(m.log_time_ns)), m.log_time_ns);
  }

  bool Finish(std::uint64_t last_log_time_ns) { return Publish(core_.Flush(), last_log_time_ns); }

 private:
  bool Bad() {
    ++result_.bad_input;
    return true;  // bad input loses that message only
  }

  // A recorded UnitCalibration by the live tracker's rules (wire::CalibrationFeed: unknown
  // unit, malformed sample, not newer than the one in use).
  void TakeCalibration(const lvt_UnitCalibration& sample) {
    const wire::CalibrationOffer offer = feed_.OfferSample(sample);
    if (offer.taken() && !Use(offer.data)) ++result_.bad_input;
    if (offer.refused() && wire::IsBadInput(offer.reason)) ++result_.bad_input;
  }

  bool Use(const wire::UnitCalibrationData& data) {
    if (!core_.SetCalibration(data.unit_id, data.lvt.model, data.version)) return false;
    ++result_.calibrations;
    return true;
  }

  // Solutions written with the log time of the input that completed them, for both of the
  // message times and t_published_ns: the output is then a function of the input alone.
  bool Publish(const std::vector<Solution>& solutions, std::uint64_t log_time_ns) {
    for (const Solution& s : solutions) {
      ToSamples(s, samples_);
      samples_.markers().t_published_ns = static_cast<std::int64_t>(log_time_ns);
      if (!Write(
              0, &samples_.markers(), *dds::TopicTraits<lvt_Markers3D>::Descriptor(), log_time_ns))
        return false;
      ++result_.instants;
      for (lvt_RigidBodyPose& pose : samples_.poses()) {
        pose.t_published_ns = static_cast<std::int64_t>(log_time_ns);
        if (!Write(1, &pose, *dds::TopicTraits<lvt_RigidBodyPose>::Descriptor(), log_time_ns))
          return false;
        ++result_.poses;
      }
    }
    return true;
  }

  bool Write(std::size_t channel,
             const void* sample,
             const dds_topic_descriptor_t& descriptor,
             std::uint64_t log_time_ns) {
    if (const dds::Status s = dds::EncodeCdr(sample, descriptor, bytes_); !s.ok()) {
      result_.error = s.message();
      return false;
    }
    const mcap::Status s =
        out_.Write(channel, sequence_[channel]++, log_time_ns, log_time_ns, bytes_);
    if (!s.ok) result_.error = s.message;
    return s.ok;
  }

  const config::LabConfig& lab_;
  TrackerCore core_;
  recording::RecordingWriter& out_;
  const bool use_recorded_calibrations_;
  OfflineTrackingResult& result_;
  prometheus::Registry registry_;  // the feed's refusal counters; nobody scrapes them offline
  std::shared_ptr<spdlog::logger> log_;
  wire::CalibrationFeed feed_;
  dds::DecodedSample<lvt_CameraFrame> frame_;
  dds::DecodedSample<lvt_MirrorState> mirror_;
  dds::DecodedSample<lvt_UnitCalibration> calibration_;
  FrameInput frame_input_;
  std::vector<std::pair<std::int64_t, double>> mirror_samples_;
  SolutionSamples samples_;
  std::vector<std::uint8_t> bytes_;
  std::uint32_t sequence_[2] = {0, 0};
};

std::string Usable(const recording::RecordingFile& file, const char* topic, const fs::path& path) {
  const recording::RecordedTopic* t = file.FindTopic(topic);
  if (t == nullptr)
    return path.string() + ": no " + topic + " channel (`lvt record info " + path.string() +
           "` lists what it holds)";
  if (!t->usable()) return path.string() + ": " + topic + ": " + t->unusable_because;
  return {};
}

}  // namespace

OfflineTrackingResult TrackRecording(const OfflineTrackingOptions& options,
                                     const std::function<void(double)>& progress) {
  OfflineTrackingResult result;
  std::string error;
  const auto file = recording::RecordingFile::Open(options.input, &error);
  if (file == nullptr) return {.error = error};
  for (const char* topic : {"CameraFrame", "MirrorState"})
    if (std::string why = Usable(*file, topic, options.input); !why.empty()) return {.error = why};
  if (file->container().recovered())
    result.warnings.push_back(options.input.string() +
                              ": not closed by the recorder (cut off?); tracking what it holds");
  const std::optional<config::LabConfig> lab = LoadLab(options, *file, error);
  if (!lab) return {.error = error};
  std::vector<config::ConfigError> errors;
  const TrackerServiceOptions tracker_options = LoadTrackerServiceOptions(*lab, errors);
  if (!errors.empty()) return {.error = errors.front().ToString()};

  const recording::RecordedTopic* recorded_calibration = file->FindTopic("UnitCalibration");
  const bool recorded = options.calibration_dir.empty() && recorded_calibration != nullptr &&
                        recorded_calibration->usable() && recorded_calibration->messages > 0;
  result.calibration_source = !options.calibration_dir.empty()
                                  ? "files in " + options.calibration_dir.string()
                              : recorded ? "the recording's UnitCalibration messages"
                                         : "the files the lab config names";

  mcap::Status status;
  const std::string lab_text = options.lab.empty() ? file->LabConfigText() : std::string();
  auto out = recording::RecordingWriter::Open(
      options.output,
      {},
      {*recording::ChannelForTopic("Markers3D"), *recording::ChannelForTopic("RigidBodyPose")},
      {{"generator", "lvt track"},
       {"source", options.input.string()},
       {"calibration", result.calibration_source},
       {"lab", lab->name}},
      lab_text,
      &status);
  if (out == nullptr) return {.error = status.message};

  OfflineRun run(*lab, tracker_options.core, *out, recorded, result);
  if (!recorded && !run.CalibrateFromFiles(options.calibration_dir)) return result;
  const std::uint64_t total =
      file->container().statistics() ? file->container().statistics()->message_count : 0;
  std::uint64_t read = 0, last_log_ns = 0;
  mcap::IterationReport report;
  (void)file->ForEach(
      {"CameraFrame", "MirrorState", "UnitCalibration"},
      [&](const recording::RecordedTopic& topic, const mcap::MessageView& m) {
        last_log_ns = m.log_time_ns;
        if (progress && total > 0 && ++read % 20000 == 0)
          progress(static_cast<double>(read) / static_cast<double>(total));
        return run.Take(topic, m);
      },
      &report);
  if (!result.ok()) return result;
  if (report.chunks_skipped > 0)
    result.warnings.push_back(
        options.input.string() + ": " + std::to_string(report.chunks_skipped) +
        " damaged chunk(s) left out (" +
        (report.problems.empty() ? std::string("?") : report.problems.front().what) + ")");
  if (!run.Finish(last_log_ns)) return result;
  result.bad_input += run.core().counters().bad_input();
  const mcap::Status closed =
      out->Close({{"Markers3D.messages", std::to_string(result.instants)},
                  {"RigidBodyPose.messages", std::to_string(result.poses)}});
  if (!closed.ok) result.error = closed.message;
  return result;
}

}  // namespace lvt::tracker
