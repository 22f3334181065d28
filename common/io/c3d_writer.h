// C3D writer for marker trajectories (docs/formats.md "C3D"), written from the C3D.org user
// guide ("The C3D File Format"): Intel little-endian (processor type 84), 32-bit
// floating-point 3D data (POINT:SCALE < 0), no analog channels.
//
// What the file holds: every trajectory of MotionTrajectories as one POINT, in the order of
// marker_labels, frames numbered 1..N at POINT:RATE = rate_hz, in ExportOptions units and
// axes. A gap is the spec's invalid point (residual word -1, coordinates 0). Rigid-body poses
// are not written (the ROTATION group is a vendor extension we do not implement): they go to
// the body CSV (io/motion_csv.h).
#pragma once

#include <filesystem>

#include "io/motion_export.h"

namespace lvt::io {

// POINT:LABELS is one character array of fixed width (the longest label here). The guide
// advises labels of at most 16 characters; longer ones than this are refused rather than
// truncated, since a truncated label can collide with another and would no longer match the
// TRC and CSV files of the same recording.
inline constexpr int kC3dMaxLabelChars = 32;
// One POINT:LABELS array holds at most 255 entries; LABELS2.. are not written, so more
// trajectories are refused (the tracker has 128 LED addresses).
inline constexpr int kC3dMaxPoints = 255;
// POINT:FRAMES is written as a float past 65534 frames; a float counts exactly to 2^24.
inline constexpr int kC3dMaxFrames = 1 << 24;

// Checks (CheckMarkerExport plus the limits above), then writes `path` through a temporary
// renamed into place. Any failure names `path` and leaves no file there.
IoStatus WriteC3d(const MotionTrajectories& motion,
                  const ExportOptions& options,
                  const std::filesystem::path& path);

}  // namespace lvt::io
