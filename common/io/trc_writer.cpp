// TRC writer (io/trc_writer.h).
#include "io/trc_writer.h"

#include <string>

#include "io/motion_export_internal.h"
#include "io/text_fields.h"  // AppendDouble

namespace lvt::io {
namespace {

void Field(std::string& out, const std::string& text) {
  out += text;
  out += '\t';
}
// + 0.0 turns -0 (from the axis swap's negation) into 0.
void Number(std::string& out, double value) {
  AppendDouble(out, value + 0.0);
  out += '\t';
}

// The five header lines and the blank line before the data.
void AppendHeader(std::string& out,
                  const MotionTrajectories& motion,
                  const ExportOptions& options,
                  const std::filesystem::path& path) {
  const std::string frames = std::to_string(motion.frames.size());
  const std::size_t markers = motion.marker_labels.size();
  out += "PathFileType\t4\t(X/Y/Z)\t" + path.filename().string() + "\n";
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
      "\tOrigNumFrames\n";
  // The recording is the original: its rate, first frame 1 and frame count.
  Number(out, motion.rate_hz);
  Number(out, motion.rate_hz);
  Field(out, frames);
  Field(out, std::to_string(markers));
  Field(out, options.units);
  Number(out, motion.rate_hz);
  Field(out, "1");
  out += frames + "\n";
  out += "Frame#\tTime\t";
  for (const std::string& label : motion.marker_labels) out += label + "\t\t\t";
  out += "\n\t\t";
  // OpenSim checks these are X1 Y1 Z1 X2 ... numbered from 1 in order.
  for (std::size_t k = 1; k <= markers; ++k) {
    const std::string n = std::to_string(k);
    out += "X" + n + "\tY" + n + "\tZ" + n + "\t";
  }
  out += "\n\n";
}

}  // namespace

IoStatus WriteTrc(const MotionTrajectories& motion,
                  const ExportOptions& options,
                  const std::filesystem::path& path) {
  IoStatus status = CheckMarkerExport(motion, options, path.string());
  if (!status.ok) return status;
  internal::StagedFile file(path);
  status = file.Open();
  if (!status.ok) return status;
  std::string& out = file.buffer();
  AppendHeader(out, motion, options, path);
  const Eigen::Matrix3d axes = ExportAxesFromLab(options.up);
  const double units_per_m = UnitsPerMetre(options.units);
  for (std::size_t f = 0; f < motion.frames.size(); ++f) {
    Field(out, std::to_string(f + 1));
    // t = (Frame# - OrigDataStartFrame) / DataRate, as the OpenSim documentation defines it.
    Number(out, FrameTime_s(motion, f));
    for (const MarkerSample& s : motion.frames[f]) {
      if (!s.present) {
        out += "\t\t\t";
        continue;
      }
      const Eigen::Vector3d p = units_per_m * (axes * s.position_m);
      for (int axis = 0; axis < 3; ++axis) Number(out, p[axis]);
    }
    out += '\n';
    file.Flush();
  }
  return file.Commit();
}

}  // namespace lvt::io
