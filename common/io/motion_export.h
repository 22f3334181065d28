// Motion-capture export: the data model the C3D, TRC and CSV writers share (docs/formats.md).
//
// The tracker publishes, per instant, reconstructed markers (LED address 0..127, position in the
// lab's global frame, rms ray distance) and per rigid body a pose. A caller (the recorder's
// export command) gathers one instant per frame into MotionTrajectories, one trajectory per
// label, and hands it to a writer:
//   io/c3d_writer.h   WriteC3d        markers only (poses: see docs/formats.md)
//   io/trc_writer.h   WriteTrc        markers, OpenSim's marker file
//   io/motion_csv.h   WriteMarkerCsv / WriteBodyCsv
//
// Units and frames of the data model: metres, seconds, the lab's global frame (right-handed,
// +z up). The writers convert to the file's units (ExportOptions::units) and axes
// (ExportOptions::up) on the way out; nothing here is in file units.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/calibration_data.h"  // IoStatus

namespace lvt::io {

// One trajectory at one frame.
struct MarkerSample {
  // false: the tracker did not reconstruct this marker at this instant (a gap); the other
  // members are then ignored.
  bool present = false;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // lab frame, m
  // Rms distance of the marker's rays from the reconstructed point (m), >= 0.
  double residual_m = 0.0;
  // Bit k set: camera/mirror unit k+1 contributed a ray; 0 = not known. C3D stores seven
  // bits (C3D.org "Camera Contribution Mask"); the text formats do not store it.
  std::uint8_t unit_mask = 0;
};

// One rigid body at one frame.
struct BodySample {
  bool valid = false;  // false: no pose at this instant; the other members are ignored
  // p_lab = R_global_from_body * p_body + t_m.
  Eigen::Matrix3d R_global_from_body = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_m = Eigen::Vector3d::Zero();
  double rms_residual_m = 0.0;  // rms marker residual of the pose fit (m), >= 0
};

// A recording cut into frames at a constant rate. Frame f (0-based here, written 1-based) is
// the instant first_t_ns + f / rate_hz; an instant with nothing reconstructed is still a frame
// (all samples absent), so that the files' constant-rate time axis stays true.
struct MotionTrajectories {
  double rate_hz = 0.0;         // frames per second (> 0, finite)
  std::int64_t first_t_ns = 0;  // lab time of frame 1 (ns)
  // Lab time of each frame (ns), strictly increasing; empty: first_t_ns + f / rate_hz. Only
  // the CSV files carry it (column lab_t_ns); C3D and TRC have the rate alone.
  std::vector<std::int64_t> frame_t_ns;

  // One entry per trajectory. Labels are the caller's (plan: "<body>_<marker index>" for
  // markers of a rigid body, "M<id>" otherwise); see LabelProblem for what a label may hold.
  std::vector<std::string> marker_labels;
  std::vector<int> marker_ids;                    // LED address per trajectory (0..32767), or empty
  std::vector<std::vector<MarkerSample>> frames;  // frames[f][trajectory]

  // Rigid bodies (optional): body_frames[f][body], with as many frames as `frames` when both
  // are given.
  std::vector<std::string> body_names;
  std::vector<std::vector<BodySample>> body_frames;
};

// Axes of the written coordinates.
enum class UpAxis {
  // The lab frame as it is: +z up (`--z-up`).
  kZ,
  // +y up, as OpenSim expects: a rotation of +90 degrees about x that takes lab +z to +y and
  // keeps the frame right-handed: (x, y, z)_file = (x_lab, z_lab, -y_lab).
  kY,
};

struct ExportOptions {
  UpAxis up = UpAxis::kY;
  // Length unit of the files: "mm" (the biomechanics default) or "m".
  std::string units = "mm";
  // C3D MANUFACTURER:SOFTWARE and :VERSION (COMPANY is always "Large Volume TRACK").
  std::string software = "lvt";
  std::string software_version = "unknown";
};

// The rotation from lab axes to file axes: p_file = ExportAxesFromLab(up) * p_lab, and a body
// pose becomes (A R, A t) with A this matrix.
inline Eigen::Matrix3d ExportAxesFromLab(UpAxis up) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  if (up == UpAxis::kY) a << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return a;
}

// Length units per metre of ExportOptions::units (1000 for "mm", 1 for "m"), 0 when unknown.
double UnitsPerMetre(std::string_view units);

// Time of frame f (0-based) in the files: f / rate_hz, so frame 1 is at 0 s (the TRC Time
// column and the CSV t_s column; C3D derives the same from POINT:RATE).
inline double FrameTime_s(const MotionTrajectories& motion, std::size_t f) {
  return static_cast<double>(f) / motion.rate_hz;
}
// Lab time of frame f (ns): frame_t_ns[f] when given, else first_t_ns + f / rate_hz.
std::int64_t FrameLabTime_ns(const MotionTrajectories& motion, std::size_t f);

// Why `label` cannot name a trajectory or a body in every format ("" when it can): 1..64
// printable ASCII characters other than space, comma and double quote (a TRC or CSV header
// field must stay one field; C3D labels are 7-bit ASCII by recommendation).
std::string LabelProblem(std::string_view label);

// Everything the marker writers (C3D, TRC, marker CSV) check before they open the file: a
// finite positive rate, at least one frame and one trajectory, unique valid labels, one
// marker_id per trajectory (or none), every frame with one sample per trajectory, lab times
// strictly increasing, and every present sample finite with a residual >= 0. Non-finite
// values are refused, not written as gaps: a NaN from the tracker is a fault to be seen, and
// an absent sample is said with present = false. `target` is the file named in the status.
IoStatus CheckMarkerExport(const MotionTrajectories& motion,
                           const ExportOptions& options,
                           std::string_view target);
// The same for the body CSV: at least one frame and one body, unique valid names, every valid
// pose finite with R a rotation (orthonormal within 1e-6, det +1).
IoStatus CheckBodyExport(const MotionTrajectories& motion,
                         const ExportOptions& options,
                         std::string_view target);

}  // namespace lvt::io
