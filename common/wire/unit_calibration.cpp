#include "wire/unit_calibration.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>

#include "dds/sample_util.h"
#include "geometry/row_major.h"

namespace lvt::wire {
namespace {

using dds::BorrowSequence;
using dds::GetString;
using dds::SetString;
using dds::Status;
using dds::ViewSequence;
using geometry::FromArray;
using geometry::FromRowMajor;
using geometry::ToArray;
using geometry::ToRowMajor;

using Table = photogrammetry::InternalCorrectionTable;
constexpr int kNodes = Table::kNodesPerAxis;

bool AllFinite(const double* values, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(values[i])) return false;
  return true;
}

// A rotation read off the wire must be one: the tracker would otherwise build a virtual
// camera that is not a rigid motion and triangulate garbage without noticing.
bool Orthonormal(const Eigen::Matrix3d& m) {
  return (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         std::abs(std::abs(m.determinant()) - 1.0) < 1e-6;
}

bool Fail(std::string& error, const std::string& text) {
  error = text;
  return false;
}

}  // namespace

bool ToSample(const UnitCalibrationData& data, UnitCalibrationSample& out, std::string& error) {
  if (data.unit_id < 1) return Fail(error, "unit_id " + std::to_string(data.unit_id) + " < 1");
  if (data.version < 1) return Fail(error, "version 0 is not a calibration version");
  lvt_UnitCalibration& s = out.sample_;
  s = lvt_UnitCalibration{};
  s.unit_id = data.unit_id;
  s.version = data.version;
  s.t_created_ns = data.t_created_ns;
  if (Status st = SetString(s.internal_calibration_file, data.internal_calibration_file); !st.ok())
    return Fail(error, "internal_calibration_file: " + st.message());
  if (Status st = SetString(s.lvt_calibration_file, data.lvt_calibration_file); !st.ok())
    return Fail(error, "lvt_calibration_file: " + st.message());
  if (Status st = SetString(s.source_digest, data.source_digest); !st.ok())
    return Fail(error, "source_digest: " + st.message());

  const io::InternalCalibrationFile& in = data.internal;
  s.principal_distance_su = in.principal_distance_su;
  s.principal_point_su[0] = in.principal_point_su.x();
  s.principal_point_su[1] = in.principal_point_su.y();
  s.grid_columns = kNodes;
  s.grid_rows = kNodes;
  s.grid_origin_su[0] = s.grid_origin_su[1] = Table::NodePositionSu(0);
  s.grid_step_su[0] = s.grid_step_su[1] = Table::kSquareSu;
  out.correction_u_su_.assign(kNodes * kNodes, 0.0);
  out.correction_v_su_.assign(kNodes * kNodes, 0.0);
  for (int iv = 0; iv < kNodes; ++iv) {
    for (int iu = 0; iu < kNodes; ++iu) {
      const int index = iv * kNodes + iu;  // i (u) fastest, as the IDL says
      if (!in.table.NodeValid(iu, iv)) {
        out.correction_u_su_[index] = std::numeric_limits<double>::quiet_NaN();
        out.correction_v_su_[index] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      const Eigen::Vector2d c = in.table.NodeCorrection(iu, iv);
      out.correction_u_su_[index] = c.x();
      out.correction_v_su_[index] = c.y();
    }
  }
  BorrowSequence(s.correction_u_su, std::span<const double>(out.correction_u_su_));
  BorrowSequence(s.correction_v_su, std::span<const double>(out.correction_v_su_));
  s.internal_rms_su = in.fit.rms_su;

  const io::LvtUnitCalibrationFile& lvt = data.lvt;
  const calibration::UnitModel& model = lvt.model;
  ToRowMajor(model.M_cm, s.mirror_from_camera_rotation);
  ToArray(model.x_cm, s.x_cm_m);
  ToRowMajor(model.M_om, s.mirror_from_global_rotation);
  ToArray(model.x_om, s.x_om_m);
  s.gamma_rad = model.gamma_rad;
  s.encoder_zero_rad = model.encoder_zero_rad;
  out.harmonics_.clear();
  if (model.encoder_harmonic_cos_rad != 0.0 || model.encoder_harmonic_sin_rad != 0.0) {
    lvt_EncoderHarmonic h{};
    h.order = static_cast<uint16_t>(model.encoder_harmonic_cycles);
    h.cos_rad = model.encoder_harmonic_cos_rad;
    h.sin_rad = model.encoder_harmonic_sin_rad;
    out.harmonics_.push_back(h);
  }
  BorrowSequence(s.encoder_harmonics, std::span<const lvt_EncoderHarmonic>(out.harmonics_));
  s.lvt_rms_su = lvt.rms_su;
  s.lvt_observations = static_cast<uint32_t>(std::max(0, lvt.num_observations));
  return true;
}

bool FromSample(const lvt_UnitCalibration& s, UnitCalibrationData& data, std::string& error) {
  const std::string who = "UnitCalibration(unit " + std::to_string(s.unit_id) + " version " +
                          std::to_string(s.version) + "): ";
  if (s.unit_id < 1) return Fail(error, who + "unit_id < 1");
  if (s.version < 1) return Fail(error, who + "version 0");
  if (s.grid_columns != kNodes || s.grid_rows != kNodes)
    return Fail(error,
                who + "grid_columns x grid_rows = " + std::to_string(s.grid_columns) + " x " +
                    std::to_string(s.grid_rows) + ", expected " + std::to_string(kNodes) + " x " +
                    std::to_string(kNodes) + " (4.2.1)");
  for (int a = 0; a < 2; ++a) {
    if (std::abs(s.grid_origin_su[a] - Table::NodePositionSu(0)) > 1e-9 ||
        std::abs(s.grid_step_su[a] - Table::kSquareSu) > 1e-9)
      return Fail(
          error,
          who + "grid_origin_su/grid_step_su differ from the thesis grid (23 SU + 81 SU steps)");
  }
  const auto du = ViewSequence(s.correction_u_su);
  const auto dv = ViewSequence(s.correction_v_su);
  if (du.size() != kNodes * kNodes || dv.size() != kNodes * kNodes)
    return Fail(error,
                who + "correction_u_su/correction_v_su have " + std::to_string(du.size()) + "/" +
                    std::to_string(dv.size()) + " entries, expected 2601");
  if (!(std::isfinite(s.principal_distance_su) && s.principal_distance_su > 0.0))
    return Fail(error, who + "principal_distance_su must be finite and > 0");
  if (!AllFinite(s.principal_point_su, 2))
    return Fail(error, who + "principal_point_su not finite");
  const Eigen::Matrix3d m_cm = FromRowMajor(s.mirror_from_camera_rotation);
  const Eigen::Matrix3d m_om = FromRowMajor(s.mirror_from_global_rotation);
  if (!AllFinite(s.mirror_from_camera_rotation, 9) || !Orthonormal(m_cm))
    return Fail(error, who + "mirror_from_camera_rotation is not an orthonormal matrix");
  if (!AllFinite(s.mirror_from_global_rotation, 9) || !Orthonormal(m_om))
    return Fail(error, who + "mirror_from_global_rotation is not an orthonormal matrix");
  if (!AllFinite(s.x_cm_m, 3) || !AllFinite(s.x_om_m, 3))
    return Fail(error, who + "x_cm_m/x_om_m not finite");
  if (!std::isfinite(s.gamma_rad) || !std::isfinite(s.encoder_zero_rad))
    return Fail(error, who + "gamma_rad/encoder_zero_rad not finite");
  const auto harmonics = ViewSequence(s.encoder_harmonics);
  if (harmonics.size() > 1)
    return Fail(error,
                who + std::to_string(harmonics.size()) +
                    " encoder harmonics; this version models one (6.1.1)");
  for (const lvt_EncoderHarmonic& h : harmonics) {
    if (h.order < 1 || !std::isfinite(h.cos_rad) || !std::isfinite(h.sin_rad))
      return Fail(error, who + "encoder_harmonics[0]: order >= 1 and finite amplitudes required");
  }

  UnitCalibrationData d;
  d.unit_id = s.unit_id;
  d.version = s.version;
  d.t_created_ns = s.t_created_ns;
  d.internal_calibration_file = std::string(GetString(s.internal_calibration_file));
  d.lvt_calibration_file = std::string(GetString(s.lvt_calibration_file));
  d.source_digest = std::string(GetString(s.source_digest));
  d.internal.unit_id = s.unit_id;
  d.internal.source = d.internal_calibration_file;
  d.internal.principal_distance_su = s.principal_distance_su;
  d.internal.principal_point_su = {s.principal_point_su[0], s.principal_point_su[1]};
  d.internal.fit.rms_su = s.internal_rms_su;
  for (int iv = 0; iv < kNodes; ++iv) {
    for (int iu = 0; iu < kNodes; ++iu) {
      const int index = iv * kNodes + iu;
      const bool valid = std::isfinite(du[index]) && std::isfinite(dv[index]);
      d.internal.table.SetNode(
          iu, iv, valid ? Eigen::Vector2d(du[index], dv[index]) : Eigen::Vector2d::Zero(), valid);
    }
  }
  d.lvt.unit_id = s.unit_id;
  calibration::UnitModel& model = d.lvt.model;
  model.M_cm = m_cm;
  model.x_cm = FromArray(s.x_cm_m);
  model.M_om = m_om;
  model.x_om = FromArray(s.x_om_m);
  model.gamma_rad = s.gamma_rad;
  model.encoder_zero_rad = s.encoder_zero_rad;
  if (!harmonics.empty()) {
    model.encoder_harmonic_cycles = harmonics[0].order;
    model.encoder_harmonic_cos_rad = harmonics[0].cos_rad;
    model.encoder_harmonic_sin_rad = harmonics[0].sin_rad;
    d.lvt.harmonic_estimated = true;
  }
  d.lvt.rms_su = s.lvt_rms_su;
  d.lvt.num_observations = static_cast<int>(s.lvt_observations);
  d.lvt.principal_distance_su = s.principal_distance_su;
  d.lvt.principal_point_su = d.internal.principal_point_su;
  d.lvt.internal_calibration = d.internal_calibration_file;
  data = std::move(d);
  return true;
}

LoadedUnitCalibration LoadUnitCalibrationFiles(int unit_id,
                                               const std::string& internal_path,
                                               const std::string& lvt_path) {
  LoadedUnitCalibration out;
  out.data.unit_id = unit_id;
  out.data.version = 1;
  out.data.internal_calibration_file = internal_path;
  out.data.lvt_calibration_file = lvt_path;
  out.data.internal.unit_id = unit_id;
  out.data.lvt.unit_id = unit_id;
  if (!internal_path.empty()) {
    io::InternalCalibrationFileResult r = io::ReadInternalCalibration(internal_path);
    if (!r.usable()) {
      out.ok = false;
      out.error = r.status.ToString();
      return out;
    }
    out.data.internal = std::move(r.data);
    out.has_internal = true;
  }
  if (!lvt_path.empty()) {
    io::LvtUnitCalibrationFileResult r = io::ReadLvtUnitCalibration(lvt_path);
    if (!r.usable()) {
      out.ok = false;
      out.error = r.status.ToString();
      return out;
    }
    out.data.lvt = std::move(r.data);
    out.has_lvt = true;
  }
  const auto wrong_unit = [&](const char* what, const std::string& path, int id) {
    out.ok = false;
    out.wrong_unit = true;
    out.error = std::string(what) + " calibration file " + path + " is for unit " +
                std::to_string(id) + ", not unit " + std::to_string(unit_id);
  };
  // When it was made: the files carry no time, so the newer file's modification time (what
  // a lab's calibration age on the dashboard shows, docs/metrics.md).
  for (const std::string* path : {&internal_path, &lvt_path}) {
    std::error_code ec;
    if (path->empty()) continue;
    const auto written = std::filesystem::last_write_time(*path, ec);
    if (ec) continue;
    const std::int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::file_clock::to_sys(written).time_since_epoch())
                                .count();
    out.data.t_created_ns = std::max(out.data.t_created_ns, ns);
  }
  if (out.has_internal && out.data.internal.unit_id != unit_id)
    wrong_unit("internal", internal_path, out.data.internal.unit_id);
  else if (out.has_lvt && out.data.lvt.unit_id != unit_id)
    wrong_unit("LVT", lvt_path, out.data.lvt.unit_id);
  return out;
}

}  // namespace lvt::wire
