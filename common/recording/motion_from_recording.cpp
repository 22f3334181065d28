#include "recording/motion_from_recording.h"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <cstdio>
#include <map>
#include <unordered_map>
#include <utility>

#include "dds/cdr.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "io/c3d_writer.h"
#include "recording/conventions.h"

namespace lvt::recording {
namespace {

constexpr std::size_t kMaxMarkers = lvt_MAX_MARKERS;
// Progress is reported this often (in messages): often enough for a line every ~2 s, rarely
// enough to cost nothing.
constexpr std::uint64_t kProgressEvery = 4096;
// No writer takes more frames than a C3D can count, and the frames are held in memory: a span
// beyond this is a clock jump or a wrong t_ns rather than a take.
constexpr std::size_t kMaxFrames = static_cast<std::size_t>(io::kC3dMaxFrames);

const char* const kMarkersTopic = dds::TopicTraits<lvt_Markers3D>::kName;
const char* const kPosesTopic = dds::TopicTraits<lvt_RigidBodyPose>::kName;

bool IsData(lvt_Marker3DQuality quality) {
  return quality == lvt_POINT_OK || quality == lvt_POINT_EXTRAPOLATED;
}

// One Markers3D message as the first pass keeps it: 24 bytes, so an hour at 200 Hz is ~17 MB.
struct Instant {
  std::int64_t t_ns = 0;
  std::bitset<kMaxMarkers> present = {};
};

struct FirstPass {
  std::vector<Instant> instants = {};         // decoded Markers3D, in file order
  std::vector<std::string> pose_bodies = {};  // body names, in order of first appearance
};

// Where each instant goes (the result of PlaceFrames).
struct Layout {
  std::int64_t t0_ns = 0;
  double period_ns = 0.0;
  std::size_t frames = 0;
  std::vector<std::int64_t> frame_of_instant = {};  // -1: outside the range or a duplicate
  std::vector<std::int64_t> frame_t_ns = {};        // per frame: its instant's t_ns
  std::vector<bool> occupied = {};                  // per frame: an instant is there
  std::unordered_map<std::int64_t, std::size_t> frame_of_t = {};
  std::vector<int> trajectory_of_id = {};  // per marker id, -1: not a trajectory
};

std::string Name(const RecordingFile& file) { return file.container().source_name(); }

std::string CheckChannels(const RecordingFile& file, bool read_poses) {
  for (const RecordedTopic& t : file.topics()) {
    const bool markers = t.topic == kMarkersTopic;
    if (!markers && !(read_poses && t.topic == kPosesTopic)) continue;
    const std::string expected =
        markers ? lvt_Markers3D_desc.m_typename : lvt_RigidBodyPose_desc.m_typename;
    if (!t.usable())
      return Name(file) + ": channel " + t.topic +
             " cannot be decoded by this build: " + t.unusable_because;
    if (t.type_name != expected)
      return Name(file) + ": channel " + t.topic + " carries " + t.type_name + ", not " + expected;
  }
  return {};
}

void AddIterationWarning(const mcap::Status& status, MotionFromRecording& out) {
  if (!status.ok) out.warnings.push_back(status.message + "; exporting the rest");
}

// Decodes one recorded message; a message that does not decode is counted, not fatal.
template <typename T>
bool Decode(const mcap::MessageView& m, dds::DecodedSample<T>& sample, MotionFromRecording& out) {
  if (sample.Decode(m.data).ok()) return true;
  ++out.undecodable_messages;
  return false;
}

FirstPass ReadTimes(const RecordingFile& file,
                    const MotionReadOptions& options,
                    MotionFromRecording& out) {
  FirstPass pass;
  std::vector<std::string> topics = {kMarkersTopic};
  if (options.read_poses) topics.emplace_back(kPosesTopic);
  dds::DecodedSample<lvt_Markers3D> markers;
  dds::DecodedSample<lvt_RigidBodyPose> pose;
  std::uint64_t read = 0;
  const mcap::Status status =
      file.ForEach(topics, [&](const RecordedTopic& t, const mcap::MessageView& m) {
        if (++read % kProgressEvery == 0 && options.progress) options.progress(1, read);
        if (t.topic == kMarkersTopic) {
          if (!Decode(m, markers, out)) return true;
          Instant instant;
          instant.t_ns = markers.get().t_ns;
          for (const lvt_Marker3D& marker : dds::ViewSequence(markers.get().markers))
            if (marker.marker_id < kMaxMarkers && IsData(marker.quality))
              instant.present.set(marker.marker_id);
          pass.instants.push_back(instant);
        } else if (Decode(m, pose, out)) {
          const std::string name(dds::GetString(pose.get().body_name));
          if (std::find(pass.pose_bodies.begin(), pass.pose_bodies.end(), name) ==
              pass.pose_bodies.end())
            pass.pose_bodies.push_back(name);
        }
        return true;
      });
  if (options.progress) options.progress(1, read);
  out.messages_read += read;
  AddIterationWarning(status, out);
  return pass;
}

// t - origin (ns): exact for any span a take can have, infinite when the difference does not
// even fit 64 bits (a corrupt t_ns), which the frame-count check then refuses.
double Since_ns(std::int64_t t, std::int64_t origin) {
  std::int64_t d = 0;
  if (__builtin_sub_overflow(t, origin, &d)) return t > origin ? HUGE_VAL : -HUGE_VAL;
  return static_cast<double>(d);
}

// The median step between distinct instants (`t` sorted, distinct): robust to a missing
// instant (a double step) and to a duplicate (a tiny one), which a mean over the span is not.
double MedianStep_ns(const std::vector<std::int64_t>& t) {
  std::vector<double> steps(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) steps[i - 1] = Since_ns(t[i], t[i - 1]);
  const auto mid = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
  std::nth_element(steps.begin(), mid, steps.end());
  if (steps.size() % 2 == 1) return *mid;
  return (*std::max_element(steps.begin(), mid) + *mid) / 2.0;
}

// The median step is one step, quantised as the tracker's t_ns are (a double of lab-clock ns
// holds multiples of 256 ns), so a 200 Hz take gives 200.0026 Hz. Counting frames step by step
// with it (robust to its drift over a long take) and fitting t = a + f * period over every
// instant averages that out.
double FittedPeriod_ns(const std::vector<std::int64_t>& t, double median_ns) {
  std::vector<double> f(t.size(), 0.0), since(t.size(), 0.0);
  for (std::size_t i = 1; i < t.size(); ++i) {
    since[i] = Since_ns(t[i], t[0]);
    f[i] = f[i - 1] + std::round(Since_ns(t[i], t[i - 1]) / median_ns);
  }
  const double n = static_cast<double>(t.size());
  double f_mean = 0.0, t_mean = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    f_mean += f[i] / n;
    t_mean += since[i] / n;
  }
  double sff = 0.0, sft = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    sff += (f[i] - f_mean) * (f[i] - f_mean);
    sft += (f[i] - f_mean) * (since[i] - t_mean);
  }
  const double period = sft / sff;
  return sff > 0.0 && std::isfinite(period) && period > 0.0 ? period : median_ns;
}

// The whole rate in Hz when it is as good as the fitted one: taking it moves no instant of the
// take by more than kSnapPeriods of a period, so the frame grid, which the files carry as the
// rate alone, stays where the instants are.
constexpr double kSnapPeriods = 0.05;
double SnappedPeriod_ns(double period_ns, double span_ns) {
  const double whole_hz = std::round(1e9 / period_ns);
  if (!(whole_hz >= 1.0)) return period_ns;
  const double snapped = 1e9 / whole_hz;
  const double frames = span_ns / period_ns;
  return std::abs(snapped - period_ns) * frames <= kSnapPeriods * period_ns ? snapped : period_ns;
}

// The frame period of the recording (0 when it holds fewer than two distinct instants).
double EstimatePeriod_ns(std::vector<std::int64_t> t, MotionFromRecording& out) {
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  if (t.size() < 2) return 0.0;
  out.median_step_ns = MedianStep_ns(t);
  if (!(out.median_step_ns > 0.0) || !std::isfinite(out.median_step_ns)) return 0.0;
  const double fitted = FittedPeriod_ns(t, out.median_step_ns);
  return SnappedPeriod_ns(fitted, Since_ns(t.back(), t.front()));
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f s", s);
  return text;
}

// Label order: the bodies' markers as the config lists them, then the other ids ascending.
void OrderTrajectories(const std::bitset<kMaxMarkers>& present,
                       const std::vector<config::BodyConfig>& bodies,
                       Layout& layout,
                       io::MotionTrajectories& motion) {
  std::vector<std::pair<std::pair<std::size_t, std::size_t>, int>> order;
  for (std::size_t id = 0; id < kMaxMarkers; ++id) {
    if (!present.test(id)) continue;
    std::pair<std::size_t, std::size_t> key = {bodies.size(), id};
    for (std::size_t b = 0; b < bodies.size() && key.first == bodies.size(); ++b) {
      const auto& ids = bodies[b].marker_ids;
      const auto at = std::find(ids.begin(), ids.end(), static_cast<int>(id));
      if (at != ids.end()) key = {b, static_cast<std::size_t>(at - ids.begin())};
    }
    order.push_back({key, static_cast<int>(id)});
  }
  std::sort(order.begin(), order.end());
  layout.trajectory_of_id.assign(kMaxMarkers, -1);
  for (std::size_t j = 0; j < order.size(); ++j) {
    layout.trajectory_of_id[static_cast<std::size_t>(order[j].second)] = static_cast<int>(j);
    motion.marker_ids.push_back(order[j].second);
    motion.marker_labels.push_back(MarkerLabel(bodies, order[j].second));
  }
}

// Where t_ns falls on the frame grid, in frames (round it for the frame index).
double FramePosition(std::int64_t t_ns, const Layout& layout) {
  return Since_ns(t_ns, layout.t0_ns) / layout.period_ns;
}

// The rate, the frame of every instant, the duplicates, and which markers are trajectories.
// Returns an error or "".
std::string PlaceFrames(const std::vector<Instant>& instants,
                        const MotionReadOptions& options,
                        const std::vector<config::BodyConfig>& bodies,
                        const std::string& name,
                        Layout& layout,
                        MotionFromRecording& out) {
  std::vector<std::int64_t> times(instants.size());
  for (std::size_t i = 0; i < instants.size(); ++i) times[i] = instants[i].t_ns;
  layout.period_ns = EstimatePeriod_ns(times, out);
  if (!(layout.period_ns > 0.0) || !std::isfinite(layout.period_ns))
    return name + ": its " + std::to_string(instants.size()) +
           " Markers3D messages hold a single instant: there is no frame rate to export at";
  out.rate_hz = 1e9 / layout.period_ns;
  const std::int64_t first = *std::min_element(times.begin(), times.end());
  const std::int64_t last = *std::max_element(times.begin(), times.end());
  const double from_ns = options.from_s.value_or(0.0) * 1e9;
  const double to_ns = options.to_s ? *options.to_s * 1e9 : HUGE_VAL;
  const double span_ns = Since_ns(last, first);
  auto in_range = [&](std::int64_t t) {
    const double since = Since_ns(t, first);
    return since >= from_ns && since <= to_ns;
  };
  std::optional<std::int64_t> t0;
  for (const std::int64_t t : times)
    if (in_range(t) && (!t0 || t < *t0)) t0 = t;
  if (!t0)
    return name + ": no Markers3D instant between " + Seconds(from_ns * 1e-9) + " and " +
           (options.to_s ? Seconds(to_ns * 1e-9) : "the end") + " (the recording spans " +
           Seconds(span_ns * 1e-9) + ")";
  layout.t0_ns = *t0;
  double last_position = 0.0;
  for (const std::int64_t t : times)
    if (in_range(t)) last_position = std::max(last_position, FramePosition(t, layout));
  if (!(last_position < static_cast<double>(kMaxFrames) - 1.0))
    return name + ": its Markers3D instants span " + Seconds(span_ns * 1e-9) + ", more than " +
           std::to_string(kMaxFrames) + " frames at " + std::to_string(out.rate_hz) +
           " Hz (a lab clock jump?); export a part with --from/--to";
  layout.frames = static_cast<std::size_t>(std::llround(last_position)) + 1;
  layout.frame_t_ns.assign(layout.frames, 0);
  layout.occupied.assign(layout.frames, false);
  layout.frame_of_instant.assign(instants.size(), -1);
  std::bitset<kMaxMarkers> present;
  for (std::size_t i = 0; i < instants.size(); ++i) {
    if (!in_range(times[i])) continue;
    const std::int64_t f = std::llround(FramePosition(times[i], layout));
    const auto slot = static_cast<std::size_t>(f);
    if (layout.occupied[slot]) {
      ++out.duplicate_instants;
      continue;
    }
    layout.occupied[slot] = true;
    layout.frame_t_ns[slot] = times[i];
    layout.frame_of_instant[i] = f;
    layout.frame_of_t.emplace(times[i], static_cast<std::size_t>(f));
    present |= instants[i].present;
    ++out.instants;
  }
  OrderTrajectories(present, bodies, layout, out.motion);
  return {};
}

void FillMarkers(const lvt_Markers3D& sample,
                 std::size_t frame,
                 const Layout& layout,
                 MotionFromRecording& out) {
  std::vector<io::MarkerSample>& row = out.motion.frames[frame];
  for (const lvt_Marker3D& marker : dds::ViewSequence(sample.markers)) {
    if (marker.marker_id >= kMaxMarkers) {
      ++out.markers_out_of_range;
      continue;
    }
    if (!IsData(marker.quality)) {
      ++out.markers_flagged_as_gaps;
      continue;
    }
    io::MarkerSample& s = row[static_cast<std::size_t>(layout.trajectory_of_id[marker.marker_id])];
    if (s.present) continue;  // the same id twice in one instant: the first stands
    s.present = true;
    s.position_m = {marker.position_m[0], marker.position_m[1], marker.position_m[2]};
    s.residual_m = marker.rms_ray_distance_m;
    for (const std::int32_t unit : dds::ViewSequence(marker.unit_ids))
      if (unit >= 1 && unit <= 8) s.unit_mask |= static_cast<std::uint8_t>(1u << (unit - 1));
  }
}

void FillPose(const lvt_RigidBodyPose& pose,
              const Layout& layout,
              const std::map<std::string, std::size_t>& body_index,
              MotionFromRecording& out) {
  const auto body = body_index.find(std::string(dds::GetString(pose.body_name)));
  if (body == body_index.end()) return;  // the first pass lists every name: not reached
  std::size_t frame = 0;
  if (const auto instant = layout.frame_of_t.find(pose.t_ns); instant != layout.frame_of_t.end()) {
    frame = instant->second;
  } else {
    // No exported Markers3D instant has its t_ns: outside --from/--to, a duplicate instant
    // (left out with its markers), or its Markers3D message was lost (then it takes its frame).
    const double at = FramePosition(pose.t_ns, layout);
    if (!(at > -0.5 && at < static_cast<double>(layout.frames) - 0.5)) return;
    frame = static_cast<std::size_t>(std::llround(at));
    if (layout.occupied[frame]) {
      ++out.poses_left_out;
      return;
    }
  }
  io::BodySample& s = out.motion.body_frames[frame][body->second];
  if (s.valid || !pose.valid) return;
  s.valid = true;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      s.R_global_from_body(r, c) = pose.global_from_body_rotation[3 * r + c];
  s.t_m = {pose.global_from_body_translation_m[0],
           pose.global_from_body_translation_m[1],
           pose.global_from_body_translation_m[2]};
  s.rms_residual_m = pose.rms_residual_m;
}

void ReadSamples(const RecordingFile& file,
                 const MotionReadOptions& options,
                 const Layout& layout,
                 MotionFromRecording& out) {
  io::MotionTrajectories& motion = out.motion;
  motion.frames.assign(layout.frames, std::vector<io::MarkerSample>(motion.marker_labels.size()));
  motion.body_frames.assign(options.read_poses ? layout.frames : 0,
                            std::vector<io::BodySample>(motion.body_names.size()));
  std::map<std::string, std::size_t> body_index;
  for (std::size_t b = 0; b < motion.body_names.size(); ++b) body_index[motion.body_names[b]] = b;
  std::vector<std::string> topics = {kMarkersTopic};
  if (options.read_poses) topics.emplace_back(kPosesTopic);
  dds::DecodedSample<lvt_Markers3D> markers;
  dds::DecodedSample<lvt_RigidBodyPose> pose;
  MotionFromRecording ignored;  // the first pass counted the undecodable messages already
  std::size_t instant = 0;
  std::uint64_t read = 0;
  (void)file.ForEach(topics, [&](const RecordedTopic& t, const mcap::MessageView& m) {
    if (++read % kProgressEvery == 0 && options.progress) options.progress(2, read);
    if (t.topic == kMarkersTopic) {
      if (!Decode(m, markers, ignored)) return true;
      const std::int64_t frame = layout.frame_of_instant[instant++];
      if (frame >= 0) FillMarkers(markers.get(), static_cast<std::size_t>(frame), layout, out);
    } else if (Decode(m, pose, ignored)) {
      FillPose(pose.get(), layout, body_index, out);
    }
    return true;
  });
  if (options.progress) options.progress(2, read);
  out.messages_read += read;
}

// The bodies for labels: the option's, else the recording's lab config (or none, with a note).
std::vector<config::BodyConfig> LabelBodies(const RecordingFile& file,
                                            const MotionReadOptions& options,
                                            MotionFromRecording& out) {
  if (options.bodies) {
    out.labels_from = "option";
    return *options.bodies;
  }
  const std::string text = file.LabConfigText();
  if (text.empty()) {
    out.notes.push_back(Name(file) +
                        " holds no lab config: every marker is labelled M<id> (--lab LAB.toml "
                        "gives the bodies)");
    return {};
  }
  std::filesystem::path folder;
  if (const mcap::StringMap* lab = file.FindMetadata(kLabConfigMetadata)) {
    if (const auto path = lab->find("path"); path != lab->end())
      folder = std::filesystem::path(path->second).parent_path();
  }
  LabBodies parsed = ParseLabBodies(text, Name(file) + " (lab config)", folder);
  if (!parsed.error.empty()) {
    out.notes.push_back(parsed.error +
                        ": every marker is labelled M<id> (--lab LAB.toml "
                        "gives the bodies)");
    return {};
  }
  out.labels_from = "recording";
  return std::move(parsed.bodies);
}

void Summarise(const Layout& layout, MotionFromRecording& out) {
  io::MotionTrajectories& motion = out.motion;
  motion.rate_hz = out.rate_hz;
  motion.first_t_ns = layout.t0_ns;
  motion.frame_t_ns = layout.frame_t_ns;
  out.gaps.assign(motion.marker_labels.size(), 0);
  for (std::size_t f = 0; f < layout.frames; ++f) {
    // An empty frame is on the nominal grid: half a period from its neighbours' instants, so
    // the lab times stay strictly increasing.
    if (!layout.occupied[f]) {
      ++out.empty_frames;
      motion.frame_t_ns[f] = layout.t0_ns + std::llround(static_cast<double>(f) * layout.period_ns);
    }
    for (std::size_t j = 0; j < out.gaps.size(); ++j)
      if (!motion.frames[f][j].present) ++out.gaps[j];
  }
  for (std::size_t b = 0; b < motion.body_names.size(); ++b) {
    BodySummary s{motion.body_names[b], 0, 0};
    for (const auto& row : motion.body_frames) ++(row[b].valid ? s.valid_frames : s.invalid_frames);
    out.bodies.push_back(std::move(s));
  }
}

void AddCountNotes(const std::string& name, MotionFromRecording& out) {
  if (out.undecodable_messages > 0)
    out.warnings.push_back(name + ": " + std::to_string(out.undecodable_messages) +
                           " Markers3D/RigidBodyPose messages did not decode and were left out");
  if (out.markers_out_of_range > 0)
    out.warnings.push_back(name + ": " + std::to_string(out.markers_out_of_range) +
                           " markers with an id outside 0.." + std::to_string(kMaxMarkers - 1) +
                           " were left out");
  if (out.duplicate_instants > 0)
    out.notes.push_back(std::to_string(out.duplicate_instants) +
                        " instants fell on a frame already taken and were left out (the first "
                        "one stands); is the tracker's rate constant?");
  if (out.poses_left_out > 0)
    out.notes.push_back(std::to_string(out.poses_left_out) +
                        " poses had no frame of their own and were left out");
  if (out.empty_frames > out.instants)
    out.notes.push_back(
        "more than half of the frames are empty: the tracker paused or the lab "
        "clock jumped; --from/--to exports a part");
}

}  // namespace

LabBodies ParseLabBodies(std::string_view toml_text,
                         std::string_view file_name,
                         const std::filesystem::path& folder) {
  config::ConfigResult parsed = config::ParseLabConfig(toml_text, file_name, folder);
  LabBodies out;
  for (const config::ConfigError& e : parsed.errors) {
    if (e.key_path.rfind("body", 0) == 0 || e.key_path.empty()) {
      out.error = e.ToString();
      return out;
    }
  }
  if (!parsed.config) {
    out.error = std::string(file_name) + ": not a lab config";
    return out;
  }
  out.bodies = std::move(parsed.config->bodies);
  return out;
}

std::string MarkerLabel(const std::vector<config::BodyConfig>& bodies, int marker_id) {
  for (const config::BodyConfig& body : bodies) {
    const auto at = std::find(body.marker_ids.begin(), body.marker_ids.end(), marker_id);
    if (at != body.marker_ids.end())
      return body.name + "_" + std::to_string(at - body.marker_ids.begin() + 1);
  }
  char label[16];
  std::snprintf(label, sizeof label, "M%03d", marker_id);
  return label;
}

MotionFromRecording ReadMotion(const RecordingFile& file, const MotionReadOptions& options) {
  MotionFromRecording out;
  const std::string name = Name(file);
  out.error = CheckChannels(file, options.read_poses);
  if (!out.ok()) return out;
  const mcap::StringMap* totals = file.FindMetadata(kTotalsMetadata);
  out.complete =
      totals != nullptr && totals->count("complete") != 0 && totals->at("complete") == "true";
  if (!out.complete)
    out.warnings.push_back(name +
                           " was not closed by the recorder (cut off?): exporting what it "
                           "holds; `lvt record repair` rebuilds its summary");
  if (file.container().recovered()) {
    const mcap::ReadProblem& p = file.container().problems().front();
    out.warnings.push_back(name + ": " + std::to_string(file.container().problems().size()) +
                           " problem(s) in the container, the first at byte " +
                           std::to_string(p.offset) + ": " + p.what);
  }
  const std::vector<config::BodyConfig> bodies = LabelBodies(file, options, out);
  const FirstPass first = ReadTimes(file, options, out);
  if (first.instants.empty()) {
    out.error = out.undecodable_messages > 0
                    ? name + ": none of its Markers3D messages decodes (damaged?)"
                    : name +
                          " has no Markers3D messages (was the tracker running? `lvt record "
                          "info " +
                          name + "` lists what it holds)";
    return out;
  }
  Layout layout;
  out.error = PlaceFrames(first.instants, options, bodies, name, layout, out);
  if (!out.ok()) return out;
  // Bodies: the lab's order for those it lists, then the others by name.
  std::vector<std::string> others;
  for (const config::BodyConfig& b : bodies)
    if (std::find(first.pose_bodies.begin(), first.pose_bodies.end(), b.name) !=
        first.pose_bodies.end())
      out.motion.body_names.push_back(b.name);
  for (const std::string& b : first.pose_bodies)
    if (std::find(out.motion.body_names.begin(), out.motion.body_names.end(), b) ==
        out.motion.body_names.end())
      others.push_back(b);
  std::sort(others.begin(), others.end());
  out.motion.body_names.insert(out.motion.body_names.end(), others.begin(), others.end());
  ReadSamples(file, options, layout, out);
  Summarise(layout, out);
  AddCountNotes(name, out);
  return out;
}

}  // namespace lvt::recording
