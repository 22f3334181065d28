// The input files of `lvt triangulate` (docs/cli-triangulate.md): CAMS.json, the calibrated
// cameras, and OBS.csv, their image observations. Every field is checked against the range
// documented there ("Ranges"); every error names the file, the line and the field.
//
// A cameras file is all or nothing: one bad camera and no camera is used (a wrong camera would
// move every point it sees). An observations file is read line by line: a bad line is refused
// with its reason and, when its frame and marker could be read, so is the point it belongs to
// (a point triangulated from the remaining rays would be a different measurement); every other
// point is unaffected.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/calibration_data.h"  // IoStatus
#include "photogrammetry/camera_model.h"
#include "photogrammetry/opencv_lens.h"

namespace lvt::io {

// The documented ranges (docs/cli-triangulate.md "Ranges").
inline constexpr std::size_t kMaxTriangulationCameras = 1000;
inline constexpr std::size_t kMaxCameraIdLength = 255;
inline constexpr std::int64_t kMaxCameraIntegerId = 2147483647;
inline constexpr double kMaxCameraCentreM = 1000.0;     // |x_oc| per axis
inline constexpr double kMaxPrincipalDistance = 1e7;    // d in (0, 1e7], units of u, v
inline constexpr double kMaxImageCoordinate = 1e7;      // |u_p|, |u| in the units of u, v
inline constexpr double kMaxNormalisedCoordinate = 10;  // |(u - u_p) / d|: 84 deg off axis
inline constexpr double kRotationTolerance = 1e-6;      // |M^T M - I|
inline constexpr std::int64_t kMaxFrame = 1'000'000'000'000;
inline constexpr std::int64_t kMaxMarker = 2147483647;
inline constexpr double kMaxWeight = 1e12;          // OBS.csv weight in (0, 1e12]
inline constexpr double kMaxRodriguesNorm = 100.0;  // |rvec|, radians (any angle, modulo 2 pi)

// A camera in either form of CAMS.json: the thesis' {M, x_oc, d, up}, or OpenCV's
// {K, dist, rvec, tvec} (docs/cli-triangulate.md). For an OpenCV camera, `camera.intrinsics`
// holds d = sqrt(fx fy) and u_p = (cx, cy), which the range check of observations uses.
struct TriangulationCamera {
  std::string id;  // as text: the `camera` column of OBS.csv is matched against it
  int line = 0;    // where its object starts in the file
  photogrammetry::Camera camera = {};
  std::optional<photogrammetry::OpenCvLens> opencv;

  // (u, v) -> the normalised coordinates of eq. 2.5: (u - u_p) / d, or OpenCV's model
  // inverted. Empty where that model cannot be inverted.
  std::optional<Eigen::Vector2d> Normalized(const Eigen::Vector2d& uv) const;
  // Units of u, v per normalised unit at `normalized`: how an image noise in u, v becomes a
  // normalised one (d; for OpenCV, OpenCvLens::PixelsPerNormalizedAt).
  double UnitsPerNormalized(const Eigen::Vector2d& normalized) const;
};

struct TriangulationCamerasResult {
  std::vector<TriangulationCamera> cameras;  // empty unless every camera is good
  std::vector<IoStatus> errors;              // every problem found, in file order
  bool usable() const { return errors.empty(); }
};

TriangulationCamerasResult ReadTriangulationCameras(const std::filesystem::path& path);
TriangulationCamerasResult ParseTriangulationCameras(std::string_view text,
                                                     std::string_view source_name);

struct ImageObservation {
  std::int64_t frame = 0;
  std::int64_t marker = 0;
  std::string camera;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();          // in the camera's units (as d and u_p)
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();  // TriangulationCamera::Normalized(uv)
  double weight = 1.0;  // the `weight` column (relative inverse variance), else 1
  double sigma = 0.0;   // the `sigma` column (units of u, v), else 0
  int line = 0;
};

// The optional sixth column of OBS.csv.
enum class ObservationUncertainty { kNone, kWeight, kSigma };

using PointKey = std::pair<std::int64_t, std::int64_t>;  // (frame, marker)

struct RefusedObservation {
  IoStatus error;
  bool has_point = false;  // frame and marker were read: the point is refused with the line
  PointKey point = {};
};

struct ImageObservationsResult {
  // The file as a whole: cannot be read, no or a wrong header. Then nothing below is set.
  IoStatus status;
  ObservationUncertainty uncertainty = ObservationUncertainty::kNone;
  // Every line that passed, in file order, including those of refused points.
  std::vector<ImageObservation> observations;
  std::vector<RefusedObservation> refused_lines;
  // Points with at least one refused line: none of their lines may be used.
  std::set<PointKey> refused_points;
  bool usable() const { return status.ok; }
};

// `cameras` by id: an unknown id, the normalised range and the lens model are checked per line.
using CamerasById = std::map<std::string, TriangulationCamera>;
ImageObservationsResult ReadImageObservations(const std::filesystem::path& path,
                                              const CamerasById& cameras);
ImageObservationsResult ParseImageObservations(std::string_view text,
                                               std::string_view source_name,
                                               const CamerasById& cameras);

}  // namespace lvt::io
