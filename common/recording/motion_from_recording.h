// The tracker's recorded output as motion-capture trajectories (docs/formats.md "Exporting a
// recording"): Markers3D and RigidBodyPose messages of a recording turned into
// io::MotionTrajectories, one frame per tracker instant at a constant rate, for the C3D, TRC
// and CSV writers. `lvt export` is this plus the writers; tests call it without the CLI.
//
// What counts as data: a marker of quality POINT_OK or POINT_EXTRAPOLATED. Every other
// quality (POINT_HIGH_SKEW, POINT_REJECTED_BY_BODY, or a value this build does not know) is
// the tracker saying "do not use": it becomes a gap, never a position in a lab's file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "config/lab_config.h"
#include "io/motion_export.h"
#include "recording/recording_file.h"

namespace lvt::recording {

// The [[body]] sections of a lab config, for labels; error says why there are none.
struct LabBodies {
  std::vector<config::BodyConfig> bodies = {};
  std::string error = {};
};

// Parses `toml_text` (as config::ParseLabConfig) and keeps its bodies. Only problems of the
// [[body]] sections make an error: the rest of a recorded config (paths of another host, keys
// of another version) does not matter to labels.
LabBodies ParseLabBodies(std::string_view toml_text,
                         std::string_view file_name,
                         const std::filesystem::path& folder);

// "<body>_<k>" for the k-th (1-based) marker of a body, else "M<id>" with at least 3 digits.
std::string MarkerLabel(const std::vector<config::BodyConfig>& bodies, int marker_id);

struct MotionReadOptions {
  // Bodies for labels; nullopt: the lab config stored in the recording (none stored, or not
  // usable: every marker is M<id>, with a note).
  std::optional<std::vector<config::BodyConfig>> bodies = {};
  bool read_poses = false;  // also RigidBodyPose into body_names / body_frames
  // Seconds from the recording's first Markers3D instant; instants outside are left out.
  std::optional<double> from_s = {};
  std::optional<double> to_s = {};
  // Called every few thousand messages read and once after each pass: the pass (1 or 2;
  // the file is read twice, first for times and markers present, then for the samples) and
  // the messages read in it.
  std::function<void(int pass, std::uint64_t messages)> progress = {};
};

struct BodySummary {
  std::string name = {};
  std::size_t valid_frames = 0;
  std::size_t invalid_frames = 0;  // a pose with valid = false, or no pose at that frame
};

struct MotionFromRecording {
  // Empty when `motion` is usable; else what is wrong, naming the file.
  std::string error = {};
  io::MotionTrajectories motion = {};

  // Data lost before the export: the recorder did not close the file (cut off), the container
  // was damaged (chunks or records skipped), or messages did not decode. One line each.
  std::vector<std::string> warnings = {};
  // Facts worth a line that lose nothing (where labels come from, duplicate instants).
  std::vector<std::string> notes = {};
  bool complete = false;  // closed by the recorder (its totals metadata is present)

  std::string labels_from = {};        // "recording", "option", or "" (every marker M<id>)
  double rate_hz = 0.0;                // the frame rate (ReadMotion says how it is estimated)
  double median_step_ns = 0.0;         // the median step between distinct Markers3D.t_ns
  std::size_t instants = 0;            // Markers3D instants placed in a frame
  std::size_t empty_frames = 0;        // frames no instant of the recording fell on
  std::size_t duplicate_instants = 0;  // a second instant in an occupied frame: left out
  std::size_t undecodable_messages = 0;
  std::size_t markers_flagged_as_gaps = 0;  // flagged samples in exported instants
  std::size_t markers_out_of_range = 0;     // marker_id >= MAX_MARKERS: left out
  std::vector<std::size_t> gaps = {};       // per trajectory (as motion.marker_labels)
  std::vector<BodySummary> bodies = {};     // per body (as motion.body_names)
  std::size_t poses_left_out = 0;           // no frame of their own (duplicate instant)
  std::uint64_t messages_read = 0;          // both passes

  bool ok() const { return error.empty(); }
};

// Reads the Markers3D (and, with read_poses, RigidBodyPose) messages of `file`. An error when
// a channel needed cannot be decoded by this build, when there is no Markers3D, when there are
// not two distinct instants to take a rate from, or when nothing lies in [from_s, to_s].
//
// Frames: the median step between the sorted distinct t_ns of the whole recording counts the
// frames from instant to instant; a least-squares fit of t_ns over those frame numbers gives
// the period, rounded to a whole rate in Hz when that moves no instant of the take by more
// than 5% of a period. Instant t goes to frame round((t - t_first) / period) with t_first the
// first instant exported. A frame no instant
// falls on is empty (every marker a gap, lab time on the nominal grid); of two instants on one
// frame the first in the file is kept. Trajectories: every marker present at least once,
// ordered as the lab's bodies and their marker_ids, then the other ids ascending. A pose goes
// to the frame of the instant with its t_ns (the tracker stamps both alike).
MotionFromRecording ReadMotion(const RecordingFile& file, const MotionReadOptions& options = {});

}  // namespace lvt::recording
