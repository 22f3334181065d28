#include "io/triangulation_input.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "config/nearest_word.h"
#include "geometry/rotation.h"
#include "io/text_fields.h"

namespace lvt::io {
namespace {

using nlohmann::json;

const std::vector<std::string> kCameraKeys = {"id", "M", "x_oc", "d", "up"};
constexpr std::string_view kObservationsHeader = "frame,marker,camera,u,v";

std::string Shortened(std::string text) {
  if (text.size() > 40) text = text.substr(0, 40) + "...";
  return text;
}

// Where the cameras and their keys are in the text. nlohmann::json keeps no positions, so
// this walks the text once, following only strings and nesting (it runs before the parser,
// to refuse absurd nesting, and its places are used once the parser has accepted the text): the
// line each element of the top-level array starts on, and the line of each key of an element that
// is an object (raw, as written between the quotes). Keys are kept in order with repeats, which is
// how a key given twice is found (the parser keeps one of them).
struct ElementPlaces {
  int line = 0;
  std::vector<std::pair<std::string, int>> keys;
};

// A cameras file nests 4 levels (list, camera, M, row); far deeper is not a cameras file, and
// printing or walking such a value recursively could exhaust the stack.
constexpr int kMaxJsonDepth = 8;

struct Places {
  std::vector<ElementPlaces> elements;
  int too_deep_line = 0;  // where the nesting first went past kMaxJsonDepth, or 0
};

Places FindPlaces(std::string_view text) {
  Places places;
  std::vector<ElementPlaces>& out = places.elements;
  int line = 1;
  int depth = 0;
  bool element_start = false;   // depth 1: the next value begins an element
  bool element_object = false;  // the current element is an object
  bool expecting_key = false;   // depth 2 in an object: the next string is a key
  bool in_string = false;
  bool escape = false;
  bool string_is_key = false;
  std::string key;
  const auto begin_element = [&] {
    if (depth == 1 && element_start) {
      out.push_back({line, {}});
      element_start = false;
    }
  };
  for (const char c : text) {
    if (in_string) {
      if (escape) {
        escape = false;
      } else if (c == '\\') {
        escape = true;
      } else if (c == '"') {
        in_string = false;
        if (string_is_key && !out.empty()) out.back().keys.emplace_back(key, line);
        continue;
      }
      if (string_is_key) key += c;
      continue;
    }
    switch (c) {
      case '\n':
        ++line;
        break;
      case '"':
        begin_element();
        in_string = true;
        string_is_key = depth == 2 && element_object && expecting_key;
        key.clear();
        break;
      case '[':
      case '{':
        begin_element();
        ++depth;
        if (depth > kMaxJsonDepth && places.too_deep_line == 0) places.too_deep_line = line;
        if (depth == 1) element_start = true;
        if (depth == 2) {
          element_object = c == '{';
          expecting_key = element_object;
        }
        break;
      case ']':
      case '}':
        --depth;
        break;
      case ',':
        if (depth == 1) element_start = true;
        if (depth == 2 && element_object) expecting_key = true;
        break;
      case ':':
        if (depth == 2) expecting_key = false;
        break;
      case ' ':
      case '\t':
      case '\r':
        break;
      default:
        begin_element();  // a number or a literal
        break;
    }
  }
  return places;
}

// A raw key as the parser decodes it (escapes such as \u0064).
std::string DecodedKey(const std::string& raw) {
  if (raw.find('\\') == std::string::npos) return raw;
  try {
    return json::parse("\"" + raw + "\"").get<std::string>();
  } catch (const json::exception&) {
    return raw;
  }
}

class CameraReader {
 public:
  CameraReader(std::string_view source, TriangulationCamerasResult& out)
      : source_(source), out_(out) {}

  void Read(std::string_view text) {
    if (const TextProblem bad = FindTextProblem(text); !bad.clean()) {
      Fail(bad.line, bad.column, bad.problem + ": not a text file");
      return;
    }
    Places places = FindPlaces(text);
    if (places.too_deep_line > 0) {
      Fail(places.too_deep_line,
           0,
           "nested deeper than " + std::to_string(kMaxJsonDepth) +
               " levels: a cameras file is a list of objects whose arrays hold numbers or rows");
      return;
    }
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::parse_error& e) {
      // The byte offset of a syntax error, as a line (e.byte counts from 1).
      const std::size_t end = std::min(static_cast<std::size_t>(e.byte), text.size());
      int line = 1;
      for (std::size_t i = 0; i + 1 < end; ++i) line += text[i] == '\n' ? 1 : 0;
      Fail(line, 0, std::string("not valid JSON: ") + e.what());
      return;
    } catch (const json::exception& e) {
      Fail(0, 0, std::string("not valid JSON: ") + e.what());
      return;
    }
    if (!doc.is_array()) {
      Fail(1, 0, "expected a list of cameras [{\"id\": ..., \"M\": ..., ...}, ...]");
      return;
    }
    if (doc.empty()) {
      Fail(1, 0, "the list of cameras is empty: give at least one camera");
      return;
    }
    if (doc.size() > kMaxTriangulationCameras) {
      Fail(1,
           0,
           "more than " + std::to_string(kMaxTriangulationCameras) + " cameras (" +
               std::to_string(doc.size()) + ")");
      return;
    }
    places_ = std::move(places.elements);
    std::map<std::string, int> line_of_id;
    std::vector<TriangulationCamera> cameras;
    for (std::size_t k = 0; k < doc.size(); ++k) {
      index_ = k;
      line_ = k < places_.size() ? places_[k].line : 0;
      id_text_.clear();
      std::optional<TriangulationCamera> camera = ReadCamera(doc[k]);
      if (!camera) continue;
      const auto [it, inserted] = line_of_id.emplace(camera->id, camera->line);
      if (!inserted) {
        Error("id", "duplicate id (camera on line " + std::to_string(it->second) + " has it)");
        continue;
      }
      cameras.push_back(std::move(*camera));
    }
    if (out_.errors.empty()) out_.cameras = std::move(cameras);
  }

 private:
  void Fail(int line, int column, std::string message) {
    out_.errors.push_back(IoStatus::Error(std::string(source_), line, column, std::move(message)));
  }

  int KeyLine(std::string_view key) const {
    if (index_ < places_.size()) {
      for (const auto& [raw, line] : places_[index_].keys)
        if (DecodedKey(raw) == key) return line;
    }
    return line_;
  }

  void Error(std::string_view key, const std::string& message) {
    std::string where = "camera " + std::to_string(index_);
    if (!id_text_.empty()) where += " (id \"" + Shortened(id_text_) + "\")";
    if (!key.empty()) where += ": \"" + std::string(key) + "\"";
    Fail(key.empty() ? line_ : KeyLine(key), 0, where + ": " + message);
  }

  // A number of `j` in [-bound, bound] (or (0, bound] with `positive`).
  bool NumberIn(const json& j, double bound, bool positive, double& value) const {
    if (!j.is_number()) return false;
    value = j.get<double>();
    return std::isfinite(value) && (positive ? value > 0.0 : value >= -bound) && value <= bound;
  }

  std::optional<TriangulationCamera> ReadCamera(const json& c) {
    if (!c.is_object()) {
      Error(
          "",
          "must be an object {\"id\", \"M\", \"x_oc\", \"d\", \"up\"}, got " + Shortened(c.dump()));
      return std::nullopt;
    }
    const std::size_t errors_before = out_.errors.size();
    // The id names the camera in every message about it, if it can be read at all.
    if (const auto id = c.find("id"); id != c.end()) {
      if (id->is_string()) id_text_ = id->get<std::string>();
      if (id->is_number_unsigned()) id_text_ = std::to_string(id->get<std::uint64_t>());
    }
    TriangulationCamera cam;
    cam.line = line_;
    // Keys first: a misspelt key is the likely reason for a missing one.
    std::vector<std::string> seen;
    if (index_ < places_.size()) {
      for (const auto& [raw, line] : places_[index_].keys) {
        const std::string key = DecodedKey(raw);
        if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
          Fail(line,
               0,
               "camera " + std::to_string(index_) + ": key \"" + Shortened(key) + "\" given twice");
        }
        seen.push_back(key);
      }
    }
    for (const auto& item : c.items()) {
      const std::string& key = item.key();
      if (std::find(kCameraKeys.begin(), kCameraKeys.end(), key) != kCameraKeys.end()) continue;
      const std::string nearest = config::NearestWord(key, kCameraKeys);
      Error(key,
            std::string("unknown key") +
                (nearest.empty() ? "" : " (did you mean \"" + nearest + "\"?)") +
                "; known keys: id, M, x_oc, d, up");
    }
    for (const std::string& key : kCameraKeys) {
      if (!c.contains(key)) Error("", "missing key \"" + key + "\"");
    }
    if (out_.errors.size() != errors_before) return std::nullopt;

    const json& id = c["id"];
    if (id.is_string()) {
      cam.id = id.get<std::string>();
      id_text_ = cam.id;
      if (cam.id.empty()) {
        Error("id", "must not be empty");
      } else if (cam.id.size() > kMaxCameraIdLength) {
        Error("id", "is longer than 255 bytes");
      } else if (cam.id.find(',') != std::string::npos || Trim(cam.id) != cam.id) {
        Error("id",
              "must not hold a comma or start or end with a space (OBS.csv could not name it)");
      }
    } else if (id.is_number_unsigned() && id.get<std::uint64_t>() <= kMaxCameraIntegerId) {
      cam.id = std::to_string(id.get<std::uint64_t>());
      id_text_ = cam.id;
    } else {
      Error(
          "id",
          "must be a non-empty string or an integer in 0..2147483647, got " + Shortened(id.dump()));
    }

    const json& m = c["M"];
    bool m_ok = m.is_array() && m.size() == 3;
    for (int r = 0; m_ok && r < 3; ++r) {
      const json& row = m[static_cast<std::size_t>(r)];
      m_ok = row.is_array() && row.size() == 3;
      for (int col = 0; m_ok && col < 3; ++col) {
        double v = 0.0;
        m_ok = NumberIn(row[static_cast<std::size_t>(col)], 1.0 + kRotationTolerance, false, v);
        cam.camera.pose.M(r, col) = v;
      }
    }
    if (!m_ok) {
      Error("M", "must be 3 rows of 3 numbers in [-1, 1], got " + Shortened(m.dump()));
    } else if (!geometry::IsOrthogonal(cam.camera.pose.M, kRotationTolerance)) {
      Error("M",
            "is not a rotation: |M^T M - I| > 1e-6 (rows must be the camera's orthonormal axes; "
            "det +1, or -1 behind a mirror)");
    }

    const json& x = c["x_oc"];
    bool x_ok = x.is_array() && x.size() == 3;
    for (int i = 0; x_ok && i < 3; ++i) {
      double v = 0.0;
      x_ok = NumberIn(x[static_cast<std::size_t>(i)], kMaxCameraCentreM, false, v);
      cam.camera.pose.x_oc(i) = v;
    }
    if (!x_ok) {
      Error("x_oc", "must be [x, y, z] with each in [-1000, 1000] m, got " + Shortened(x.dump()));
    }

    double d = 0.0;
    if (!NumberIn(c["d"], kMaxPrincipalDistance, true, d)) {
      Error("d",
            "must be a number in (0, 1e7] (principal distance, units of u, v), got " +
                Shortened(c["d"].dump()));
    }
    cam.camera.intrinsics.principal_distance_su = d;

    const json& up = c["up"];
    bool up_ok = up.is_array() && up.size() == 2;
    for (int i = 0; up_ok && i < 2; ++i) {
      double v = 0.0;
      up_ok = NumberIn(up[static_cast<std::size_t>(i)], kMaxImageCoordinate, false, v);
      cam.camera.intrinsics.principal_point_su(i) = v;
    }
    if (!up_ok) {
      Error("up",
            "must be [u_p, v_p] with each in [-1e7, 1e7] (units of u, v), got " +
                Shortened(up.dump()));
    }
    if (out_.errors.size() != errors_before) return std::nullopt;
    return cam;
  }

  std::string_view source_;
  TriangulationCamerasResult& out_;
  std::vector<ElementPlaces> places_;
  std::size_t index_ = 0;
  int line_ = 0;
  std::string id_text_;
};

// Field `i` of an observation line without its blanks. Fields past the end read as empty (the
// count is refused after frame and marker).
std::string_view TrimmedField(const FieldReader& fields, int i) {
  return i < fields.count() ? Trim(fields.Text(i)) : std::string_view();
}

// The column of field `i`'s first character that is not a blank.
int FieldColumn(const FieldReader& fields, int i) {
  const std::string_view t = fields.Text(i);
  const auto lead = t.find_first_not_of(" \t\r");
  return fields.Column(i) + static_cast<int>(lead == std::string_view::npos ? 0 : lead);
}

// The cameras' ids for a message about an unknown one, cut short after about 80 characters.
std::string KnownCameraIds(const std::map<std::string, photogrammetry::CameraIntrinsics>& cameras) {
  std::string known;
  for (const auto& [id, unused] : cameras) {
    if (known.size() > 80) {
      known += ", ...";
      break;
    }
    known += (known.empty() ? "" : ", ") + id;
  }
  return known;
}

// OBS.csv: the header, then one observation per line. A bad header stops the reading; a bad
// line is refused (and its point, when its frame and marker could be read) and the reading
// goes on.
class ObservationReader {
 public:
  ObservationReader(std::string_view source,
                    const std::map<std::string, photogrammetry::CameraIntrinsics>& cameras,
                    ImageObservationsResult& out)
      : file_(source), cameras_(cameras), out_(out) {}

  void Read(std::string_view text) {
    bool have_header = false;
    int line_no = 0;
    std::size_t pos = 0;
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
      const std::string_view raw = text.substr(pos, end - pos);
      pos = end + 1;
      ++line_no;
      const TextProblem bad = FindTextProblem(raw);
      const std::string_view line = Trim(raw);
      if (!have_header) {
        if (!bad.clean()) {
          out_.status =
              IoStatus::Error(file_, line_no, bad.column, bad.problem + ": not a text file");
          return;
        }
        if (line.empty() || line.front() == '#') continue;
        if (const IoStatus header = CheckHeader(line, line_no); !header.ok) {
          out_.status = header;
          return;
        }
        have_header = true;
        continue;
      }
      if (bad.clean() && (line.empty() || line.front() == '#')) continue;
      ReadLine(raw, bad, line_no);
    }
    if (!have_header)
      out_.status = IoStatus::Error(
          file_, 0, 0, "no header line: the first line must be 'frame,marker,camera,u,v'");
  }

 private:
  IoStatus CheckHeader(std::string_view line, int line_no) const {
    std::string header;
    const FieldReader names(line, 5);
    for (int i = 0; i < names.count(); ++i)
      header += (i > 0 ? "," : "") + std::string(Trim(names.Text(i)));
    if (header != kObservationsHeader) {
      return IoStatus::Error(
          file_,
          line_no,
          0,
          "header must be frame,marker,camera,u,v, got '" + Shortened(std::string(line)) + "'");
    }
    return IoStatus::Ok();
  }

  void Refuse(RefusedObservation refused, int line_no, int column, std::string message) {
    refused.error = IoStatus::Error(file_, line_no, column, std::move(message));
    if (refused.has_point) out_.refused_points.insert(refused.point);
    out_.refused_lines.push_back(refused);
  }

  void ReadLine(std::string_view raw, const TextProblem& bad, int line_no) {
    RefusedObservation refused;
    const FieldReader fields(raw, 5);
    // Frame and marker first, so that whatever else is wrong with the line refuses its point.
    ImageObservation o;
    o.line = line_no;
    const bool frame_ok =
        ParseInt(TrimmedField(fields, 0), o.frame) && o.frame >= 0 && o.frame <= kMaxFrame;
    const bool marker_ok =
        ParseInt(TrimmedField(fields, 1), o.marker) && o.marker >= 0 && o.marker <= kMaxMarker;
    if (frame_ok && marker_ok) {
      refused.has_point = true;
      refused.point = {o.frame, o.marker};
    }
    if (!bad.clean()) {
      Refuse(refused, line_no, bad.column, bad.problem + ": not a text line");
      return;
    }
    if (!fields.count_ok()) {
      Refuse(refused, line_no, 0, fields.CountMessage() + " (frame,marker,camera,u,v)");
      return;
    }
    if (!frame_ok) {
      Refuse(refused,
             line_no,
             FieldColumn(fields, 0),
             "frame must be an integer in 0..1000000000000, got '" +
                 Shortened(std::string(TrimmedField(fields, 0))) + "'");
      return;
    }
    if (!marker_ok) {
      Refuse(refused,
             line_no,
             FieldColumn(fields, 1),
             "marker must be an integer in 0..2147483647, got '" +
                 Shortened(std::string(TrimmedField(fields, 1))) + "'");
      return;
    }
    o.camera = std::string(TrimmedField(fields, 2));
    const auto cam = cameras_.find(o.camera);
    if (cam == cameras_.end()) {
      Refuse(refused,
             line_no,
             FieldColumn(fields, 2),
             "camera '" + Shortened(o.camera) +
                 "' is not in the cameras file (ids: " + KnownCameraIds(cameras_) + ")");
      return;
    }
    if (!ReadImagePoint(fields, cam->second, refused, o)) return;
    const auto [it, inserted] =
        first_line_.emplace(std::make_pair(refused.point, o.camera), line_no);
    if (!inserted) {
      Refuse(refused,
             line_no,
             FieldColumn(fields, 2),
             "camera '" + o.camera + "' already observed frame " + std::to_string(o.frame) +
                 " marker " + std::to_string(o.marker) + " on line " + std::to_string(it->second) +
                 ": one observation per camera and point");
      return;
    }
    out_.observations.push_back(std::move(o));
  }

  // u and v of `o`'s line into o.uv: finite, and within 10 principal distances of the
  // camera's principal point. False when the line was refused.
  bool ReadImagePoint(const FieldReader& fields,
                      const photogrammetry::CameraIntrinsics& in,
                      const RefusedObservation& refused,
                      ImageObservation& o) {
    for (int i = 0; i < 2; ++i) {
      const char* name = i == 0 ? "u" : "v";
      const std::string_view text = TrimmedField(fields, 3 + i);
      double value = 0.0;
      if (!ParseDouble(text, value) || std::abs(value) > kMaxImageCoordinate) {
        Refuse(refused,
               o.line,
               FieldColumn(fields, 3 + i),
               std::string(name) + " must be a finite number in [-1e7, 1e7], got '" +
                   Shortened(std::string(text)) + "'");
        return false;
      }
      const double normalised = (value - in.principal_point_su(i)) / in.principal_distance_su;
      if (std::abs(normalised) > kMaxNormalisedCoordinate) {
        Refuse(refused,
               o.line,
               FieldColumn(fields, 3 + i),
               std::string(name) + " = " + std::string(text) + " is " +
                   std::to_string(std::abs(normalised)) +
                   " principal distances from the principal point of camera '" + o.camera +
                   "' (at most 10, 84 deg off axis): wrong camera or units?");
        return false;
      }
      o.uv(i) = value;
    }
    return true;
  }

  const std::string file_;
  const std::map<std::string, photogrammetry::CameraIntrinsics>& cameras_;
  ImageObservationsResult& out_;
  // (frame, marker, camera) -> the line that gave it.
  std::map<std::pair<PointKey, std::string>, int> first_line_;
};

}  // namespace

TriangulationCamerasResult ParseTriangulationCameras(std::string_view text,
                                                     std::string_view source_name) {
  TriangulationCamerasResult out;
  CameraReader(source_name, out).Read(text);
  return out;
}

TriangulationCamerasResult ReadTriangulationCameras(const std::filesystem::path& path) {
  std::string text;
  const IoStatus read = ReadWholeFile(path, text);
  if (!read.ok) {
    TriangulationCamerasResult out;
    out.errors.push_back(read);
    return out;
  }
  return ParseTriangulationCameras(text, path.string());
}

ImageObservationsResult ParseImageObservations(
    std::string_view text,
    std::string_view source_name,
    const std::map<std::string, photogrammetry::CameraIntrinsics>& cameras) {
  ImageObservationsResult out;
  ObservationReader(source_name, cameras, out).Read(text);
  return out;
}

ImageObservationsResult ReadImageObservations(
    const std::filesystem::path& path,
    const std::map<std::string, photogrammetry::CameraIntrinsics>& cameras) {
  std::string text;
  const IoStatus read = ReadWholeFile(path, text);
  if (!read.ok) {
    ImageObservationsResult out;
    out.status = read;
    return out;
  }
  return ParseImageObservations(text, path.string(), cameras);
}

}  // namespace lvt::io
