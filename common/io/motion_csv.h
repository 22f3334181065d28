// CSV exports of a recording (docs/formats.md "CSV"): one row per frame, comma-separated, a
// header line of column names, numbers in their shortest round-trip form (config/number_text.h),
// an empty cell where there is no value. <u> below is ExportOptions::units ("mm" or "m"); all
// coordinates are in the ExportOptions axes.
//
// Markers, WriteMarkerCsv:
//   frame,t_s,lab_t_ns,<label>_x_<u>,<label>_y_<u>,<label>_z_<u>,<label>_residual_<u>,...
// Bodies, WriteBodyCsv (one row per frame, the bodies side by side, so that a row is an instant
// as in the marker CSV):
//   frame,t_s,lab_t_ns,<body>_valid,<body>_x_<u>,<body>_y_<u>,<body>_z_<u>,
//   <body>_qw,<body>_qx,<body>_qy,<body>_qz,<body>_rms_<u>,...
// frame is 1-based (as in C3D and TRC), t_s = (frame - 1) / rate_hz, lab_t_ns the lab time of
// the instant. The body position is the body origin; (qw, qx, qy, qz) is the unit quaternion
// of the body-to-file rotation, qw >= 0. An absent marker leaves its four cells empty; an
// invalid pose has valid 0 and its other cells empty.
#pragma once

#include <filesystem>

#include "io/motion_export.h"

namespace lvt::io {

// Each checks its part (CheckMarkerExport / CheckBodyExport), then writes `path` through a
// temporary renamed into place. Any failure names `path` and leaves no file there.
IoStatus WriteMarkerCsv(const MotionTrajectories& motion,
                        const ExportOptions& options,
                        const std::filesystem::path& path);
IoStatus WriteBodyCsv(const MotionTrajectories& motion,
                      const ExportOptions& options,
                      const std::filesystem::path& path);

}  // namespace lvt::io
