// TRC writer: OpenSim's marker file (docs/formats.md "TRC"), laid out as the OpenSim
// documentation "Marker (.trc) Files" describes and OpenSim 4's TRC reader expects:
//   PathFileType  4  (X/Y/Z)  <file name>
//   DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame
//   OrigNumFrames <their values> Frame#  Time  <label>  (two empty fields)  <label> ... (two empty
//   fields)  X1  Y1  Z1  X2 ... (blank line) one row per frame: frame number (1-based), time (s, 0
//   at frame 1), x y z per marker
// Fields are tab-separated and every field, the last included, is followed by a tab, as OpenSim
// writes them, so that an absent marker at the end of a row still counts as three fields. An
// absent marker is three empty fields, which OpenSim reads as NaN (missing).
#pragma once

#include <filesystem>

#include "io/motion_export.h"

namespace lvt::io {

// Checks (CheckMarkerExport), then writes `path` through a temporary renamed into place. Any
// failure names `path` and leaves no file there. Residuals are not part of the format.
IoStatus WriteTrc(const MotionTrajectories& motion,
                  const ExportOptions& options,
                  const std::filesystem::path& path);

}  // namespace lvt::io
