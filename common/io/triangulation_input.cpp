#include "io/triangulation_input.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "config/nearest_word.h"
#include "geometry/rotation.h"
#include "io/json_places.h"
#include "io/text_fields.h"

namespace lvt::io {
namespace {

using nlohmann::json;

const std::vector<std::string> kCameraKeys = {"id", "M", "x_oc", "d", "up"};
const std::vector<std::string> kOpenCvCameraKeys = {"id", "K", "dist", "rvec", "tvec"};
constexpr std::string_view kObservationsHeader = "frame,marker,camera,u,v";

std::string Shortened(std::string text) {
  if (text.size() > 40) text = text.substr(0, 40) + "...";
  return text;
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
      Error("",
            "must be an object {\"id\", \"M\", \"x_oc\", \"d\", \"up\"} or {\"id\", \"K\", "
            "\"dist\", \"rvec\", \"tvec\"}, got " +
                Shortened(c.dump()));
      return std::nullopt;
    }
    const std::size_t errors_before = out_.errors.size();
    // The id names the camera in every message about it, if it can be read at all.
    if (const auto id = c.find("id"); id != c.end()) {
      if (id->is_string()) id_text_ = id->get<std::string>();
      if (id->is_number_unsigned()) id_text_ = std::to_string(id->get<std::uint64_t>());
    }
    // An OpenCV camera is told by its K; its keys are then OpenCV's.
    const bool opencv = c.contains("K");
    const std::vector<std::string>& keys = opencv ? kOpenCvCameraKeys : kCameraKeys;
    CheckKeys(c, keys);
    if (out_.errors.size() != errors_before) return std::nullopt;
    TriangulationCamera cam;
    cam.line = line_;
    ReadId(c["id"], cam);
    if (opencv) {
      ReadOpenCvCamera(c, cam);
    } else {
      ReadThesisCamera(c, cam);
    }
    if (out_.errors.size() != errors_before) return std::nullopt;
    return cam;
  }

  // Keys first: a misspelt key is the likely reason for a missing one.
  void CheckKeys(const json& c, const std::vector<std::string>& keys) {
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
    std::string known;
    for (const std::string& k : keys) known += (known.empty() ? "" : ", ") + k;
    for (const auto& item : c.items()) {
      const std::string& key = item.key();
      if (std::find(keys.begin(), keys.end(), key) != keys.end()) continue;
      const std::string nearest = config::NearestWord(key, keys);
      Error(key,
            std::string("unknown key") +
                (nearest.empty() ? "" : " (did you mean \"" + nearest + "\"?)") +
                "; known keys: " + known +
                (&keys == &kOpenCvCameraKeys ? " (an OpenCV camera, since it has \"K\")" : ""));
    }
    for (const std::string& key : keys) {
      if (!c.contains(key)) Error("", "missing key \"" + key + "\"");
    }
  }

  void ReadId(const json& id, TriangulationCamera& cam) {
    if (id.is_string()) {
      cam.id = id.get<std::string>();
      id_text_ = cam.id;
      if (cam.id.empty()) {
        Error("id", "must not be empty");
      } else if (cam.id.size() > kMaxCameraIdLength) {
        Error("id", "is longer than 255 bytes");
      } else if (cam.id.find_first_of(",;") != std::string::npos || Trim(cam.id) != cam.id) {
        Error("id",
              "must not hold a comma or a semicolon or start or end with a space (OBS.csv and "
              "POINTS.csv could not name it)");
      }
    } else if (id.is_number_unsigned() && id.get<std::uint64_t>() <= kMaxCameraIntegerId) {
      cam.id = std::to_string(id.get<std::uint64_t>());
      id_text_ = cam.id;
    } else {
      Error(
          "id",
          "must be a non-empty string or an integer in 0..2147483647, got " + Shortened(id.dump()));
    }
  }

  // `n` numbers of `j`, each in [-bound, bound], into `out`; false (nothing said) otherwise.
  bool Numbers(const json& j, std::size_t n, double bound, double* out) const {
    if (!j.is_array() || j.size() != n) return false;
    for (std::size_t i = 0; i < n; ++i)
      if (!NumberIn(j[i], bound, false, out[i])) return false;
    return true;
  }

  void ReadThesisCamera(const json& c, TriangulationCamera& cam) {
    const json& m = c["M"];
    bool m_ok = m.is_array() && m.size() == 3;
    for (int r = 0; m_ok && r < 3; ++r) {
      double row[3];
      m_ok = Numbers(m[static_cast<std::size_t>(r)], 3, 1.0 + kRotationTolerance, row);
      for (int col = 0; m_ok && col < 3; ++col) cam.camera.pose.M(r, col) = row[col];
    }
    if (!m_ok) {
      Error("M", "must be 3 rows of 3 numbers in [-1, 1], got " + Shortened(m.dump()));
    } else if (!geometry::IsOrthogonal(cam.camera.pose.M, kRotationTolerance)) {
      Error("M",
            "is not a rotation: |M^T M - I| > 1e-6 (rows must be the camera's orthonormal axes; "
            "det +1, or -1 behind a mirror)");
    }
    if (!Numbers(c["x_oc"], 3, kMaxCameraCentreM, cam.camera.pose.x_oc.data())) {
      Error("x_oc",
            "must be [x, y, z] with each in [-1000, 1000] m, got " + Shortened(c["x_oc"].dump()));
    }
    double d = 0.0;
    if (!NumberIn(c["d"], kMaxPrincipalDistance, true, d)) {
      Error("d",
            "must be a number in (0, 1e7] (principal distance, units of u, v), got " +
                Shortened(c["d"].dump()));
    }
    cam.camera.intrinsics.principal_distance_su = d;
    if (!Numbers(
            c["up"], 2, kMaxImageCoordinate, cam.camera.intrinsics.principal_point_su.data())) {
      Error("up",
            "must be [u_p, v_p] with each in [-1e7, 1e7] (units of u, v), got " +
                Shortened(c["up"].dump()));
    }
  }

  // OpenCV's K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]], dist = [k1, k2, p1, p2(, k3)],
  // rvec (Rodrigues, radians), tvec (metres): X_cam = R X + t.
  void ReadOpenCvCamera(const json& c, TriangulationCamera& cam) {
    photogrammetry::OpenCvLens lens;
    const json& k = c["K"];
    double rows[3][3] = {};
    bool k_ok = k.is_array() && k.size() == 3;
    for (std::size_t r = 0; k_ok && r < 3; ++r)
      k_ok = Numbers(k[r], 3, kMaxImageCoordinate, rows[r]);
    k_ok = k_ok && rows[0][0] > 0.0 && rows[0][0] <= kMaxPrincipalDistance && rows[1][1] > 0.0 &&
           rows[1][1] <= kMaxPrincipalDistance && rows[1][0] == 0.0 && rows[2][0] == 0.0 &&
           rows[2][1] == 0.0 && rows[2][2] == 1.0;
    if (!k_ok) {
      Error("K",
            "must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy in (0, 1e7] pixels and "
            "s, cx, cy in [-1e7, 1e7], got " +
                Shortened(k.dump()));
    }
    lens.fx = rows[0][0];
    lens.skew = rows[0][1];
    lens.cx = rows[0][2];
    lens.fy = rows[1][1];
    lens.cy = rows[1][2];
    const json& dist = c["dist"];
    double coefficients[5] = {};
    if (!(dist.is_array() && (dist.size() == 4 || dist.size() == 5) &&
          Numbers(dist, dist.size(), 1e6, coefficients))) {
      Error("dist",
            "must be [k1, k2, p1, p2] or [k1, k2, p1, p2, k3] (OpenCV's rational and thin-prism "
            "terms are not supported), got " +
                Shortened(dist.dump()));
    }
    lens.k1 = coefficients[0];
    lens.k2 = coefficients[1];
    lens.p1 = coefficients[2];
    lens.p2 = coefficients[3];
    lens.k3 = coefficients[4];
    Eigen::Vector3d rvec, tvec;
    if (!Numbers(c["rvec"], 3, kMaxRodriguesNorm, rvec.data()))
      Error("rvec",
            "must be 3 numbers (Rodrigues vector, radians, each in [-100, 100]), got " +
                Shortened(c["rvec"].dump()));
    if (!Numbers(c["tvec"], 3, kMaxCameraCentreM, tvec.data()))
      Error("tvec",
            "must be 3 numbers in [-1000, 1000] (metres; multiply an OpenCV calibration in "
            "millimetres by 0.001), got " +
                Shortened(c["tvec"].dump()));
    cam.camera.pose = photogrammetry::PoseFromOpenCv(rvec, tvec);
    cam.camera.intrinsics.principal_distance_su = lens.PixelsPerNormalized();
    cam.camera.intrinsics.principal_point_su = Eigen::Vector2d(lens.cx, lens.cy);
    cam.opencv = lens;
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
std::string KnownCameraIds(const CamerasById& cameras) {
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
                    const CamerasById& cameras,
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
  // frame,marker,camera,u,v and optionally weight or sigma.
  IoStatus CheckHeader(std::string_view line, int line_no) {
    std::string header;
    const FieldReader names(line, 5);
    for (int i = 0; i < names.count(); ++i)
      header += (i > 0 ? "," : "") + std::string(Trim(names.Text(i)));
    const std::string base(kObservationsHeader);
    if (header == base + ",weight") out_.uncertainty = ObservationUncertainty::kWeight;
    if (header == base + ",sigma") out_.uncertainty = ObservationUncertainty::kSigma;
    if (header != base && out_.uncertainty == ObservationUncertainty::kNone) {
      return IoStatus::Error(file_,
                             line_no,
                             0,
                             "header must be frame,marker,camera,u,v (optionally followed by "
                             ",weight or ,sigma), got '" +
                                 Shortened(std::string(line)) + "'");
    }
    fields_ = out_.uncertainty == ObservationUncertainty::kNone ? 5 : 6;
    return IoStatus::Ok();
  }

  void Refuse(RefusedObservation refused, int line_no, int column, std::string message) {
    refused.error = IoStatus::Error(file_, line_no, column, std::move(message));
    if (refused.has_point) out_.refused_points.insert(refused.point);
    out_.refused_lines.push_back(refused);
  }

  void ReadLine(std::string_view raw, const TextProblem& bad, int line_no) {
    RefusedObservation refused;
    const FieldReader fields(raw, fields_);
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
      Refuse(refused,
             line_no,
             0,
             fields.CountMessage() + " (frame,marker,camera,u,v" +
                 (fields_ == 6 ? std::string(",") +
                                     (out_.uncertainty == ObservationUncertainty::kWeight ? "weight"
                                                                                          : "sigma")
                               : "") +
                 ")");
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
    if (!ReadUncertainty(fields, refused, o)) return;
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
                      const TriangulationCamera& camera,
                      const RefusedObservation& refused,
                      ImageObservation& o) {
    const photogrammetry::CameraIntrinsics& in = camera.camera.intrinsics;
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
    const std::optional<Eigen::Vector2d> normalized = camera.Normalized(o.uv);
    if (!normalized) {
      Refuse(refused,
             o.line,
             FieldColumn(fields, 3),
             "u, v = " + std::string(TrimmedField(fields, 3)) + ", " +
                 std::string(TrimmedField(fields, 4)) +
                 " cannot be undistorted with the lens of camera '" + o.camera +
                 "' (its distortion polynomial folds back there: outside the field it was "
                 "calibrated on?)");
      return false;
    }
    o.normalized = *normalized;
    return true;
  }

  // The weight or sigma column, when the header has one.
  bool ReadUncertainty(const FieldReader& fields,
                       const RefusedObservation& refused,
                       ImageObservation& o) {
    if (out_.uncertainty == ObservationUncertainty::kNone) return true;
    const bool weight = out_.uncertainty == ObservationUncertainty::kWeight;
    const std::string_view text = TrimmedField(fields, 5);
    double value = 0.0;
    const double bound = weight ? kMaxWeight : kMaxImageCoordinate;
    if (!ParseDouble(text, value) || !(value > 0.0) || value > bound) {
      Refuse(refused,
             o.line,
             FieldColumn(fields, 5),
             weight ? "weight must be a number in (0, 1e12] (relative inverse variance), got '" +
                          Shortened(std::string(text)) + "'"
                    : "sigma must be a number in (0, 1e7] (standard deviation of u and v, in their "
                      "units), got '" +
                          Shortened(std::string(text)) + "'");
      return false;
    }
    (weight ? o.weight : o.sigma) = value;
    return true;
  }

  const std::string file_;
  const CamerasById& cameras_;
  ImageObservationsResult& out_;
  int fields_ = 5;  // 6 with a weight or sigma column
  // (frame, marker, camera) -> the line that gave it.
  std::map<std::pair<PointKey, std::string>, int> first_line_;
};

}  // namespace

std::optional<Eigen::Vector2d> TriangulationCamera::Normalized(const Eigen::Vector2d& uv) const {
  if (opencv) return opencv->Undistort(uv);
  return photogrammetry::NormalizedFromRaw(camera.intrinsics, uv);
}

double TriangulationCamera::UnitsPerNormalized(const Eigen::Vector2d& normalized) const {
  return opencv ? opencv->PixelsPerNormalizedAt(normalized)
                : camera.intrinsics.principal_distance_su;
}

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

ImageObservationsResult ParseImageObservations(std::string_view text,
                                               std::string_view source_name,
                                               const CamerasById& cameras) {
  ImageObservationsResult out;
  ObservationReader(source_name, cameras, out).Read(text);
  return out;
}

ImageObservationsResult ReadImageObservations(const std::filesystem::path& path,
                                              const CamerasById& cameras) {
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
