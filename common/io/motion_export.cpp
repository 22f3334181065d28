// The checks and helpers the motion writers share (io/motion_export.h).
#include "io/motion_export.h"

#include <Eigen/LU>
#include <cmath>
#include <set>

#include "io/motion_export_internal.h"

namespace lvt::io {
namespace {

// Frames and trajectories are named 1-based in messages, as the files number them.
std::string Where(std::size_t f, const std::string& label) {
  return "frame " + std::to_string(f + 1) + ", '" + label + "': ";
}

IoStatus Fail(std::string_view target, const std::string& message) {
  return IoStatus::Error(std::string(target), 0, 0, message);
}

// Rate, frame count, units and lab times: what markers and bodies both need.
IoStatus CheckCommon(const MotionTrajectories& motion,
                     const ExportOptions& options,
                     std::size_t frame_count,
                     std::string_view target) {
  if (!(std::isfinite(motion.rate_hz) && motion.rate_hz > 0.0)) {
    return Fail(target,
                "rate_hz must be a finite number > 0, got " + std::to_string(motion.rate_hz));
  }
  if (UnitsPerMetre(options.units) == 0.0) {
    return Fail(target, "units must be \"mm\" or \"m\", got \"" + options.units + "\"");
  }
  if (frame_count == 0) return Fail(target, "nothing to export: the recording has no frames");
  if (!motion.frame_t_ns.empty()) {
    if (motion.frame_t_ns.size() != frame_count) {
      return Fail(target,
                  "frame_t_ns has " + std::to_string(motion.frame_t_ns.size()) + " entries for " +
                      std::to_string(frame_count) + " frames");
    }
    for (std::size_t f = 1; f < frame_count; ++f) {
      if (motion.frame_t_ns[f] <= motion.frame_t_ns[f - 1]) {
        return Fail(target,
                    "frame_t_ns is not strictly increasing at frame " + std::to_string(f + 1));
      }
    }
  }
  return IoStatus::Ok();
}

IoStatus CheckNames(const std::vector<std::string>& names,
                    const char* what,
                    std::string_view target) {
  std::set<std::string> seen;
  for (const std::string& name : names) {
    const std::string problem = LabelProblem(name);
    if (!problem.empty()) return Fail(target, std::string(what) + " '" + name + "': " + problem);
    if (!seen.insert(name).second) {
      return Fail(target, std::string(what) + " '" + name + "' appears twice");
    }
  }
  return IoStatus::Ok();
}

bool IsRotation(const Eigen::Matrix3d& r) {
  if (!r.allFinite()) return false;
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() < 1e-6 && r.determinant() > 0;
}

}  // namespace

double UnitsPerMetre(std::string_view units) {
  if (units == "mm") return 1000.0;
  if (units == "m") return 1.0;
  return 0.0;
}

std::int64_t FrameLabTime_ns(const MotionTrajectories& motion, std::size_t f) {
  if (!motion.frame_t_ns.empty()) return motion.frame_t_ns[f];
  return motion.first_t_ns + std::llround(static_cast<double>(f) * 1e9 / motion.rate_hz);
}

std::string LabelProblem(std::string_view label) {
  if (label.empty()) return "empty";
  if (label.size() > 64) return "longer than 64 characters";
  for (const char c : label) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7F || c == ',' || c == '"') {
      return "only printable ASCII other than space, comma and '\"' is allowed";
    }
  }
  return "";
}

IoStatus CheckMarkerExport(const MotionTrajectories& motion,
                           const ExportOptions& options,
                           std::string_view target) {
  IoStatus status = CheckCommon(motion, options, motion.frames.size(), target);
  if (!status.ok) return status;
  const std::size_t count = motion.marker_labels.size();
  if (count == 0) return Fail(target, "nothing to export: no marker trajectories");
  status = CheckNames(motion.marker_labels, "marker label", target);
  if (!status.ok) return status;
  if (!motion.marker_ids.empty()) {
    if (motion.marker_ids.size() != count) {
      return Fail(target,
                  std::to_string(motion.marker_ids.size()) + " marker_ids for " +
                      std::to_string(count) + " trajectories");
    }
    for (std::size_t k = 0; k < count; ++k) {
      if (motion.marker_ids[k] < 0 || motion.marker_ids[k] > 32767) {
        return Fail(target,
                    "marker '" + motion.marker_labels[k] + "': marker_id " +
                        std::to_string(motion.marker_ids[k]) + " is not in 0..32767");
      }
    }
  }
  for (std::size_t f = 0; f < motion.frames.size(); ++f) {
    const std::vector<MarkerSample>& frame = motion.frames[f];
    if (frame.size() != count) {
      return Fail(target,
                  "frame " + std::to_string(f + 1) + " has " + std::to_string(frame.size()) +
                      " samples for " + std::to_string(count) + " trajectories");
    }
    for (std::size_t k = 0; k < count; ++k) {
      const MarkerSample& s = frame[k];
      if (!s.present) continue;
      if (!s.position_m.allFinite()) {
        return Fail(target, Where(f, motion.marker_labels[k]) + "position is not finite");
      }
      if (!(std::isfinite(s.residual_m) && s.residual_m >= 0.0)) {
        return Fail(target, Where(f, motion.marker_labels[k]) + "residual must be finite and >= 0");
      }
    }
  }
  return IoStatus::Ok();
}

IoStatus CheckBodyExport(const MotionTrajectories& motion,
                         const ExportOptions& options,
                         std::string_view target) {
  IoStatus status = CheckCommon(motion, options, motion.body_frames.size(), target);
  if (!status.ok) return status;
  const std::size_t count = motion.body_names.size();
  if (count == 0) return Fail(target, "nothing to export: no rigid bodies");
  status = CheckNames(motion.body_names, "body name", target);
  if (!status.ok) return status;
  if (!motion.frames.empty() && motion.frames.size() != motion.body_frames.size()) {
    return Fail(target,
                std::to_string(motion.body_frames.size()) + " body frames for " +
                    std::to_string(motion.frames.size()) + " marker frames");
  }
  for (std::size_t f = 0; f < motion.body_frames.size(); ++f) {
    const std::vector<BodySample>& frame = motion.body_frames[f];
    if (frame.size() != count) {
      return Fail(target,
                  "frame " + std::to_string(f + 1) + " has " + std::to_string(frame.size()) +
                      " poses for " + std::to_string(count) + " bodies");
    }
    for (std::size_t b = 0; b < count; ++b) {
      const BodySample& s = frame[b];
      if (!s.valid) continue;
      if (!s.t_m.allFinite()) {
        return Fail(target, Where(f, motion.body_names[b]) + "translation is not finite");
      }
      if (!IsRotation(s.R_global_from_body)) {
        return Fail(target,
                    Where(f, motion.body_names[b]) + "R_global_from_body is not a rotation");
      }
      if (!(std::isfinite(s.rms_residual_m) && s.rms_residual_m >= 0.0)) {
        return Fail(target,
                    Where(f, motion.body_names[b]) + "rms_residual_m must be finite and >= 0");
      }
    }
  }
  return IoStatus::Ok();
}

namespace internal {

StagedFile::StagedFile(std::filesystem::path path) : path_(std::move(path)) {
  temporary_ = path_;
  temporary_ += ".tmp";
}

StagedFile::~StagedFile() {
  if (opened_ && !committed_) {
    out_.close();
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
}

IoStatus StagedFile::Open() {
  out_.open(temporary_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    return IoStatus::Error(path_.string(),
                           0,
                           0,
                           "cannot open for writing (via " + temporary_.filename().string() + ")");
  }
  opened_ = true;
  return IoStatus::Ok();
}

void StagedFile::Flush(bool force) {
  constexpr std::size_t kChunk = std::size_t{4} << 20;
  if (!force && buffer_.size() < kChunk) return;
  out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  buffer_.clear();
}

IoStatus StagedFile::Commit() {
  Flush(true);
  out_.flush();
  const bool written = static_cast<bool>(out_);
  out_.close();
  if (!written || out_.fail()) {
    return IoStatus::Error(path_.string(), 0, 0, "write error (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(temporary_, path_, ec);
  if (ec) return IoStatus::Error(path_.string(), 0, 0, "cannot rename into place: " + ec.message());
  committed_ = true;
  return IoStatus::Ok();
}

}  // namespace internal
}  // namespace lvt::io
