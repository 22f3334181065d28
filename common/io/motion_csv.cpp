// Marker and body CSV exports (io/motion_csv.h).
#include "io/motion_csv.h"

#include <Eigen/Geometry>
#include <string>

#include "io/motion_export_internal.h"
#include "io/text_fields.h"  // AppendDouble

namespace lvt::io {
namespace {

// + 0.0 turns -0 (from the axis swap's negation) into 0.
void Cell(std::string& out, double value) {
  out += ',';
  AppendDouble(out, value + 0.0);
}

void AppendRowStart(std::string& out, const MotionTrajectories& motion, std::size_t f) {
  out += std::to_string(f + 1);
  Cell(out, FrameTime_s(motion, f));
  out += ',';
  out += std::to_string(FrameLabTime_ns(motion, f));
}

// The rows, streamed through `file`; `append_samples` adds one frame's cells.
template <typename AppendSamples>
IoStatus WriteRows(internal::StagedFile& file,
                   const MotionTrajectories& motion,
                   std::size_t frame_count,
                   AppendSamples append_samples) {
  std::string& out = file.buffer();
  for (std::size_t f = 0; f < frame_count; ++f) {
    AppendRowStart(out, motion, f);
    append_samples(out, f);
    out += '\n';
    file.Flush();
  }
  return file.Commit();
}

}  // namespace

IoStatus WriteMarkerCsv(const MotionTrajectories& motion,
                        const ExportOptions& options,
                        const std::filesystem::path& path) {
  IoStatus status = CheckMarkerExport(motion, options, path.string());
  if (!status.ok) return status;
  internal::StagedFile file(path);
  status = file.Open();
  if (!status.ok) return status;
  std::string& out = file.buffer();
  const std::string& u = options.units;
  out += "frame,t_s,lab_t_ns";
  for (const std::string& label : motion.marker_labels) {
    for (const char* column : {"_x_", "_y_", "_z_", "_residual_"}) out += "," + label + column + u;
  }
  out += '\n';
  const Eigen::Matrix3d axes = ExportAxesFromLab(options.up);
  const double units_per_m = UnitsPerMetre(u);
  return WriteRows(file, motion, motion.frames.size(), [&](std::string& row, std::size_t f) {
    for (const MarkerSample& s : motion.frames[f]) {
      if (!s.present) {
        row += ",,,,";
        continue;
      }
      const Eigen::Vector3d p = units_per_m * (axes * s.position_m);
      for (int axis = 0; axis < 3; ++axis) Cell(row, p[axis]);
      Cell(row, units_per_m * s.residual_m);
    }
  });
}

IoStatus WriteBodyCsv(const MotionTrajectories& motion,
                      const ExportOptions& options,
                      const std::filesystem::path& path) {
  IoStatus status = CheckBodyExport(motion, options, path.string());
  if (!status.ok) return status;
  internal::StagedFile file(path);
  status = file.Open();
  if (!status.ok) return status;
  std::string& out = file.buffer();
  const std::string& u = options.units;
  out += "frame,t_s,lab_t_ns";
  for (const std::string& name : motion.body_names) {
    out += "," + name + "_valid";
    for (const char* axis : {"_x_", "_y_", "_z_"}) out += "," + name + axis + u;
    for (const char* q : {"_qw", "_qx", "_qy", "_qz"}) out += "," + name + q;
    out += "," + name + "_rms_" + u;
  }
  out += '\n';
  const Eigen::Matrix3d axes = ExportAxesFromLab(options.up);
  const double units_per_m = UnitsPerMetre(u);
  return WriteRows(file, motion, motion.body_frames.size(), [&](std::string& row, std::size_t f) {
    for (const BodySample& s : motion.body_frames[f]) {
      if (!s.valid) {
        row += ",0,,,,,,,,";
        continue;
      }
      row += ",1";
      const Eigen::Vector3d t = units_per_m * (axes * s.t_m);
      for (int axis = 0; axis < 3; ++axis) Cell(row, t[axis]);
      // The rotation from body axes to file axes is A R (io/motion_export.h).
      Eigen::Quaterniond q(Eigen::Matrix3d(axes * s.R_global_from_body));
      q.normalize();
      if (q.w() < 0) q.coeffs() = -q.coeffs();  // q and -q are the same rotation
      Cell(row, q.w());
      Cell(row, q.x());
      Cell(row, q.y());
      Cell(row, q.z());
      Cell(row, units_per_m * s.rms_residual_m);
    }
  });
}

}  // namespace lvt::io
