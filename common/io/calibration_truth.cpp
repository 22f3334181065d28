#include "io/calibration_truth.h"

#include <nlohmann/json.hpp>

#include "io/text_fields.h"

namespace lvt::io {
namespace {

using nlohmann::json;

json ToJson(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json ToJson(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }
// Row-major: [[r00, r01, r02], [r10, ...], ...], as a reader would write it down.
json ToJson(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

// Parsing throws nlohmann::json::exception with the JSON path in our message; the public
// functions turn it into an IoStatus, so no exception leaves this file.

[[noreturn]] void Throw(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

double Number(const json& j, const std::string& path) {
  if (!j.is_number()) Throw(path, "expected a number");
  return j.get<double>();
}

Eigen::Vector3d Vec3(const json& j, const std::string& path) {
  if (!j.is_array() || j.size() != 3) Throw(path, "expected an array of 3 numbers");
  return {Number(j[0], path + "[0]"), Number(j[1], path + "[1]"), Number(j[2], path + "[2]")};
}

Eigen::Vector2d Vec2(const json& j, const std::string& path) {
  if (!j.is_array() || j.size() != 2) Throw(path, "expected an array of 2 numbers");
  return {Number(j[0], path + "[0]"), Number(j[1], path + "[1]")};
}

Eigen::Matrix3d Mat3(const json& j, const std::string& path) {
  if (!j.is_array() || j.size() != 3) Throw(path, "expected 3 rows of 3 numbers");
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) m.row(r) = Vec3(j[r], path + "[" + std::to_string(r) + "]");
  return m;
}

const json& Key(const json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key)) Throw(path, std::string("missing key '") + key + "'");
  return j.at(key);
}

int Int(const json& j, const std::string& path) {
  if (!j.is_number_integer()) Throw(path, "expected an integer");
  return j.get<int>();
}

}  // namespace

std::string FormatCalibrationTruth(const CalibrationTruth& truth) {
  json root;
  root["format"] = "lvt-calibration-truth";
  root["format_version"] = 1;
  root["lab_name"] = truth.lab_name;
  root["seed"] = truth.seed;
  root["effects_switched_off"] = truth.effects_switched_off;
  json units = json::array();
  for (const UnitTruth& u : truth.units) {
    json j;
    j["unit_id"] = u.unit_id;
    j["camera_from_global"] = ToJson(u.camera_from_global);
    j["camera_centre_m"] = ToJson(u.camera_centre_m);
    j["principal_distance_su"] = u.principal_distance_su;
    j["principal_point_su"] = ToJson(u.principal_point_su);
    j["axis_point_m"] = ToJson(u.axis_point_m);
    j["axis_direction"] = ToJson(u.axis_direction);
    j["mirror_point_m"] = ToJson(u.mirror_point_m);
    j["mirror_normal"] = ToJson(u.mirror_normal);
    j["M_cm"] = ToJson(u.M_cm);
    j["x_cm"] = ToJson(u.x_cm);
    j["M_om"] = ToJson(u.M_om);
    j["x_om"] = ToJson(u.x_om);
    j["gamma_rad"] = u.gamma_rad;
    j["encoder_periodic_amplitude_rad"] = u.encoder_periodic_amplitude_rad;
    j["encoder_periodic_cycles_per_rev"] = u.encoder_periodic_cycles_per_rev;
    j["encoder_periodic_phase_rad"] = u.encoder_periodic_phase_rad;
    j["encoder_noise_std_rad"] = u.encoder_noise_std_rad;
    json plotter = json::array();
    for (std::size_t k = 0; k < u.camera_from_plotter_rotation.size(); ++k) {
      plotter.push_back({{"rotation", ToJson(u.camera_from_plotter_rotation[k])},
                         {"translation_m", ToJson(u.camera_from_plotter_translation_m[k])}});
    }
    j["camera_from_plotter"] = plotter;
    json distortion = json::array();
    for (const DistortionSample& s : u.distortion) {
      distortion.push_back(
          json::array({s.ideal_su.x(), s.ideal_su.y(), s.distortion_su.x(), s.distortion_su.y()}));
    }
    j["distortion_u_v_du_dv_su"] = distortion;
    units.push_back(j);
  }
  root["units"] = units;
  json structure = json::array();
  for (const StructureMarker& m : truth.structure_true) {
    structure.push_back({{"marker_id", m.marker_id}, {"position_m", ToJson(m.position_m)}});
  }
  root["structure_true"] = structure;
  json placements = json::array();
  for (const PlacementTruth& p : truth.placements) {
    placements.push_back(
        {{"placement", p.placement},
         {"global_from_structure_rotation", ToJson(p.global_from_structure_rotation)},
         {"global_from_structure_translation_m", ToJson(p.global_from_structure_translation_m)},
         {"table_axis_direction", ToJson(p.table_axis_direction)}});
  }
  root["placements"] = placements;
  return root.dump(1) + "\n";
}

IoStatus WriteCalibrationTruth(const CalibrationTruth& truth, const std::filesystem::path& path) {
  return WriteWholeFile(path, FormatCalibrationTruth(truth));
}

namespace {

// The optional list of virtual-lab effects the run switched off (names, checked by the caller).
std::vector<std::string> EffectNames(const json& effects) {
  if (!effects.is_array()) Throw("$.effects_switched_off", "expected an array of names");
  std::vector<std::string> names;
  for (std::size_t i = 0; i < effects.size(); ++i) {
    if (!effects[i].is_string())
      Throw("$.effects_switched_off[" + std::to_string(i) + "]", "expected a string");
    names.push_back(effects[i].get<std::string>());
  }
  return names;
}

}  // namespace

CalibrationTruthResult ParseCalibrationTruth(std::string_view text, std::string_view source_name) {
  CalibrationTruthResult result;
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // nlohmann reports a byte offset; turn it into the line and column a reader looks for.
    int line = 1;
    int column = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    result.status = IoStatus::Error(std::string(source_name), line, column, e.what());
    return result;
  }
  try {
    CalibrationTruth& t = result.truth;
    if (Key(root, "format", "$") != "lvt-calibration-truth") {
      Throw("$.format", "must be lvt-calibration-truth");
    }
    if (Int(Key(root, "format_version", "$"), "$.format_version") != 1) {
      Throw("$.format_version", "unsupported version");
    }
    const json& lab = Key(root, "lab_name", "$");
    if (!lab.is_string()) Throw("$.lab_name", "expected a string");
    t.lab_name = lab.get<std::string>();
    const json& seed = Key(root, "seed", "$");
    if (!seed.is_number_unsigned() && !seed.is_number_integer())
      Throw("$.seed", "expected an integer");
    t.seed = seed.get<std::uint64_t>();
    if (root.contains("effects_switched_off"))
      t.effects_switched_off = EffectNames(root["effects_switched_off"]);
    const json& units = Key(root, "units", "$");
    if (!units.is_array()) Throw("$.units", "expected an array");
    for (std::size_t i = 0; i < units.size(); ++i) {
      const std::string p = "$.units[" + std::to_string(i) + "]";
      const json& j = units[i];
      UnitTruth u;
      u.unit_id = Int(Key(j, "unit_id", p), p + ".unit_id");
      u.camera_from_global = Mat3(Key(j, "camera_from_global", p), p + ".camera_from_global");
      u.camera_centre_m = Vec3(Key(j, "camera_centre_m", p), p + ".camera_centre_m");
      u.principal_distance_su =
          Number(Key(j, "principal_distance_su", p), p + ".principal_distance_su");
      u.principal_point_su = Vec2(Key(j, "principal_point_su", p), p + ".principal_point_su");
      u.axis_point_m = Vec3(Key(j, "axis_point_m", p), p + ".axis_point_m");
      u.axis_direction = Vec3(Key(j, "axis_direction", p), p + ".axis_direction");
      u.mirror_point_m = Vec3(Key(j, "mirror_point_m", p), p + ".mirror_point_m");
      u.mirror_normal = Vec3(Key(j, "mirror_normal", p), p + ".mirror_normal");
      u.M_cm = Mat3(Key(j, "M_cm", p), p + ".M_cm");
      u.x_cm = Vec3(Key(j, "x_cm", p), p + ".x_cm");
      u.M_om = Mat3(Key(j, "M_om", p), p + ".M_om");
      u.x_om = Vec3(Key(j, "x_om", p), p + ".x_om");
      u.gamma_rad = Number(Key(j, "gamma_rad", p), p + ".gamma_rad");
      u.encoder_periodic_amplitude_rad = Number(Key(j, "encoder_periodic_amplitude_rad", p),
                                                p + ".encoder_periodic_amplitude_rad");
      u.encoder_periodic_cycles_per_rev =
          Int(Key(j, "encoder_periodic_cycles_per_rev", p), p + ".encoder_periodic_cycles_per_rev");
      u.encoder_periodic_phase_rad =
          Number(Key(j, "encoder_periodic_phase_rad", p), p + ".encoder_periodic_phase_rad");
      u.encoder_noise_std_rad =
          Number(Key(j, "encoder_noise_std_rad", p), p + ".encoder_noise_std_rad");
      const json& plotter = Key(j, "camera_from_plotter", p);
      if (!plotter.is_array()) Throw(p + ".camera_from_plotter", "expected an array");
      for (std::size_t k = 0; k < plotter.size(); ++k) {
        const std::string pk = p + ".camera_from_plotter[" + std::to_string(k) + "]";
        u.camera_from_plotter_rotation.push_back(
            Mat3(Key(plotter[k], "rotation", pk), pk + ".rotation"));
        u.camera_from_plotter_translation_m.push_back(
            Vec3(Key(plotter[k], "translation_m", pk), pk + ".translation_m"));
      }
      const json& distortion = Key(j, "distortion_u_v_du_dv_su", p);
      if (!distortion.is_array()) Throw(p + ".distortion_u_v_du_dv_su", "expected an array");
      for (std::size_t k = 0; k < distortion.size(); ++k) {
        const std::string pk = p + ".distortion_u_v_du_dv_su[" + std::to_string(k) + "]";
        const json& s = distortion[k];
        if (!s.is_array() || s.size() != 4) Throw(pk, "expected [u, v, du, dv]");
        DistortionSample sample;
        sample.ideal_su = {Number(s[0], pk), Number(s[1], pk)};
        sample.distortion_su = {Number(s[2], pk), Number(s[3], pk)};
        u.distortion.push_back(sample);
      }
      t.units.push_back(std::move(u));
    }
    const json& structure = Key(root, "structure_true", "$");
    if (!structure.is_array()) Throw("$.structure_true", "expected an array");
    for (std::size_t i = 0; i < structure.size(); ++i) {
      const std::string p = "$.structure_true[" + std::to_string(i) + "]";
      StructureMarker m;
      m.marker_id = Int(Key(structure[i], "marker_id", p), p + ".marker_id");
      m.position_m = Vec3(Key(structure[i], "position_m", p), p + ".position_m");
      t.structure_true.push_back(m);
    }
    const json& placements = Key(root, "placements", "$");
    if (!placements.is_array()) Throw("$.placements", "expected an array");
    for (std::size_t i = 0; i < placements.size(); ++i) {
      const std::string p = "$.placements[" + std::to_string(i) + "]";
      const json& j = placements[i];
      PlacementTruth pl;
      pl.placement = Int(Key(j, "placement", p), p + ".placement");
      pl.global_from_structure_rotation =
          Mat3(Key(j, "global_from_structure_rotation", p), p + ".global_from_structure_rotation");
      pl.global_from_structure_translation_m =
          Vec3(Key(j, "global_from_structure_translation_m", p),
               p + ".global_from_structure_translation_m");
      pl.table_axis_direction =
          Vec3(Key(j, "table_axis_direction", p), p + ".table_axis_direction");
      t.placements.push_back(pl);
    }
  } catch (const std::exception& e) {
    result.truth = CalibrationTruth{};
    result.status = IoStatus::Error(std::string(source_name), 0, 0, e.what());
    return result;
  }
  result.status = IoStatus::Ok();
  return result;
}

CalibrationTruthResult ReadCalibrationTruth(const std::filesystem::path& path) {
  std::string text;
  IoStatus status = ReadWholeFile(path, text);
  if (!status.ok) {
    CalibrationTruthResult result;
    result.status = status;
    return result;
  }
  return ParseCalibrationTruth(text, path.string());
}

}  // namespace lvt::io
