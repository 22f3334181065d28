// C3D writer (io/c3d_writer.h). Section names below are those of the C3D.org user guide.
#include "io/c3d_writer.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "io/motion_export_internal.h"

namespace lvt::io {
namespace {

constexpr std::size_t kBlockBytes = 512;
// "Header Section": the header is block 1; the parameters follow in block 2.
constexpr int kParameterBlock = 2;
// "3D Point data format": 0x50 ('P') says the data section holds frames of 3D points.
constexpr unsigned kPointDataKey = 0x50;
// "Parameter header": byte 4 is 83 + processor type; 1 = Intel (little-endian IEEE floats).
constexpr unsigned kProcessorIntel = 83 + 1;
// "Header events": word 150 holds this key when the file supports 4-character event labels.
constexpr int kFourCharEventKey = 12345;
// "POINT:SCALE": integer data spans +-32000 counts of the scale.
constexpr double kIntegerCounts = 32000.0;
// "3D Point Residuals": the residual is one byte of multiples of |POINT:SCALE|.
constexpr long kMaxResidualCounts = 255;

void AppendU8(std::string& out, unsigned value) { out.push_back(static_cast<char>(value & 0xFFu)); }
void AppendI16(std::string& out, int value) {
  const auto bits = static_cast<std::uint16_t>(value);
  AppendU8(out, bits);
  AppendU8(out, static_cast<unsigned>(bits) >> 8);
}
void AppendF32(std::string& out, float value) {
  const auto bits = std::bit_cast<std::uint32_t>(value);
  for (int shift = 0; shift < 32; shift += 8) AppendU8(out, bits >> shift);
}
std::size_t BlocksFor(std::size_t bytes) { return (bytes + kBlockBytes - 1) / kBlockBytes; }

// "Parameter Format": the element type code, which is also the element size except for text.
enum class Type : int { kChar = -1, kInt16 = 2, kFloat = 4 };

struct Parameter {
  std::string name;
  bool locked = false;
  Type type = Type::kInt16;
  std::vector<int> dims;  // empty: a scalar
  std::string data;       // the elements, little-endian, FORTRAN (first index fastest) order
  std::string description;
};

struct Group {
  std::string name;
  int id = 0;  // 1..127, written negated in the group record
  std::string description;
  std::vector<Parameter> parameters;
};

Parameter Int16Param(std::string name, int value, std::string description, bool locked = false) {
  Parameter p{std::move(name), locked, Type::kInt16, {}, {}, std::move(description)};
  AppendI16(p.data, value);
  return p;
}
Parameter Int16Array(std::string name, const std::vector<int>& values, std::string description) {
  Parameter p{std::move(name),
              false,
              Type::kInt16,
              {static_cast<int>(values.size())},
              {},
              std::move(description)};
  for (const int v : values) AppendI16(p.data, v);
  return p;
}
Parameter FloatParam(std::string name, float value, std::string description, bool locked = false) {
  Parameter p{std::move(name), locked, Type::kFloat, {}, {}, std::move(description)};
  AppendF32(p.data, value);
  return p;
}
Parameter FloatArray(std::string name, const std::vector<float>& values, std::string description) {
  Parameter p{std::move(name),
              false,
              Type::kFloat,
              {static_cast<int>(values.size())},
              {},
              std::move(description)};
  for (const float v : values) AppendF32(p.data, v);
  return p;
}
Parameter TextParam(std::string name, const std::string& text, std::string description) {
  return Parameter{std::move(name),
                   false,
                   Type::kChar,
                   {static_cast<int>(text.size())},
                   text,
                   std::move(description)};
}
// "Parameter Arrays": a list of strings is a 2-D character array [width, count], each entry
// padded with spaces to the width of the longest.
Parameter TextArray(std::string name,
                    const std::vector<std::string>& texts,
                    std::string description) {
  std::size_t width = 0;
  for (const std::string& t : texts) width = std::max(width, t.size());
  Parameter p{std::move(name),
              false,
              Type::kChar,
              {static_cast<int>(width), static_cast<int>(texts.size())},
              {},
              std::move(description)};
  for (const std::string& t : texts) p.data += t + std::string(width - t.size(), ' ');
  return p;
}

// Metadata text from the caller, made safe for a character parameter: 7-bit printable, and
// at most 255 characters since each dimension is one byte.
std::string CleanText(const std::string& text) {
  std::string out = text.substr(0, 255);
  for (char& c : out) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u >= 0x7F) c = '?';
  }
  return out.empty() ? std::string("unknown") : out;
}

// "Group Format" and "Parameter Format". Each record's 16-bit pointer counts the bytes from
// the pointer itself to the next record; the last record's pointer is 0, which ends the list.
std::string SerializeGroups(const std::vector<Group>& groups) {
  std::vector<std::string> records;
  std::vector<std::size_t> pointer_at;
  for (const Group& g : groups) {
    std::string r;
    AppendU8(r, static_cast<unsigned>(g.name.size()));
    AppendU8(r, static_cast<unsigned>(-g.id));
    r += g.name;
    pointer_at.push_back(r.size());
    AppendI16(r, 0);
    AppendU8(r, static_cast<unsigned>(g.description.size()));
    r += g.description;
    records.push_back(std::move(r));
    for (const Parameter& p : g.parameters) {
      const int name_length = static_cast<int>(p.name.size());
      r.clear();
      AppendU8(r, static_cast<unsigned>(p.locked ? -name_length : name_length));
      AppendU8(r, static_cast<unsigned>(g.id));
      r += p.name;
      pointer_at.push_back(r.size());
      AppendI16(r, 0);
      AppendU8(r, static_cast<unsigned>(static_cast<int>(p.type)));
      AppendU8(r, static_cast<unsigned>(p.dims.size()));
      for (const int d : p.dims) AppendU8(r, static_cast<unsigned>(d));
      r += p.data;
      AppendU8(r, static_cast<unsigned>(p.description.size()));
      r += p.description;
      records.push_back(r);
    }
  }
  std::string out;
  for (std::size_t i = 0; i < records.size(); ++i) {
    std::string& r = records[i];
    if (i + 1 < records.size()) {
      const std::size_t to_next = r.size() - pointer_at[i];
      r[pointer_at[i]] = static_cast<char>(to_next & 0xFF);
      r[pointer_at[i] + 1] = static_cast<char>((to_next >> 8) & 0xFF);
    }
    out += r;
  }
  return out;
}

// How lab metres become file numbers, and the POINT:SCALE that goes with them.
struct Scaling {
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // file axes from lab axes
  double units_per_m = 1000.0;
  // |POINT:SCALE| as the file stores it (a float), which is what readers multiply the
  // residual byte by.
  float scale = 1.0f;

  Eigen::Vector3d ToFile(const Eigen::Vector3d& p_m) const { return units_per_m * (axes * p_m); }
};

// "POINT:SCALE" and "3D Data - Floating-point Format": even for float data the scale must be
// the one integer storage would use (max |coordinate| / 32000), because it is the unit of the
// residual byte. It is raised, if needed, so that the largest residual fits in 255 counts;
// coordinates then still fit in 16 bits should the file be converted to integers.
IoStatus ComputeScaling(const MotionTrajectories& motion,
                        const ExportOptions& options,
                        const std::string& target,
                        Scaling& scaling) {
  scaling.axes = ExportAxesFromLab(options.up);
  scaling.units_per_m = UnitsPerMetre(options.units);
  double max_coordinate = 0.0;
  double max_residual = 0.0;
  for (const std::vector<MarkerSample>& frame : motion.frames) {
    for (const MarkerSample& s : frame) {
      if (!s.present) continue;
      max_coordinate = std::max(max_coordinate, scaling.ToFile(s.position_m).cwiseAbs().maxCoeff());
      max_residual = std::max(max_residual, s.residual_m * scaling.units_per_m);
    }
  }
  if (max_coordinate > 1e30) {
    return IoStatus::Error(target, 0, 0, "a coordinate is too large for a 32-bit float");
  }
  double scale = std::max(max_coordinate / kIntegerCounts,
                          max_residual / static_cast<double>(kMaxResidualCounts));
  if (!(scale > 0.0)) scale = 1.0 / kIntegerCounts;  // nothing present, or all at 0
  scaling.scale = static_cast<float>(scale);
  return IoStatus::Ok();
}

// "3D Data - Floating-point Format" / "Notes for programmers - Floating-point 3D Data": the
// fourth word is the integer format's fourth word held in a float. Its high byte is the camera
// mask (seven bits: bit 8 would make the word negative, i.e. invalid), its low byte the
// residual in counts of |POINT:SCALE|. A measured point keeps at least 1 count: 0 would say
// "interpolated or filtered" ("3D Point Residuals"). An absent point is -1.
float ResidualWord(const MarkerSample& s, const Scaling& scaling) {
  if (!s.present) return -1.0f;
  const double counts = s.residual_m * scaling.units_per_m / static_cast<double>(scaling.scale);
  const long residual = std::clamp(std::lround(counts), 1L, kMaxResidualCounts);
  const int word = ((s.unit_mask & 0x7F) << 8) | static_cast<int>(residual);
  return static_cast<float>(word);
}

std::vector<Group> BuildGroups(const MotionTrajectories& motion,
                               const ExportOptions& options,
                               const Scaling& scaling,
                               int data_start) {
  const int points = static_cast<int>(motion.marker_labels.size());
  const auto frames = static_cast<std::int64_t>(motion.frames.size());
  const auto rate = static_cast<float>(motion.rate_hz);
  std::vector<std::string> descriptions;
  for (int k = 0; k < points; ++k) {
    descriptions.push_back(motion.marker_ids.empty()
                               ? "trajectory " + std::to_string(k + 1)
                               : "LED " + std::to_string(motion.marker_ids[k]));
  }
  Group point{"POINT", 1, "3D point parameters", {}};
  point.parameters = {
      Int16Param("USED", points, "Number of 3D points per frame", true),
      FloatParam("SCALE", -scaling.scale, "Negative: float data; |value| = residual unit", true),
      FloatParam("RATE", rate, "3D frame rate (Hz)", true),
      Int16Param("DATA_START", data_start, "First block of the 3D data", true),
      TextArray("LABELS", motion.marker_labels, "Trajectory labels"),
      TextArray("DESCRIPTIONS", descriptions, "Trajectory descriptions"),
      TextParam("UNITS", options.units, "Length unit of the 3D data"),
      // Viewer hints (Vicon, Mokka): which file axes point right and up on the screen.
      TextParam("X_SCREEN", "+X", "Axis pointing right on screen"),
      TextParam("Y_SCREEN", options.up == UpAxis::kY ? "+Y" : "+Z", "Axis pointing up on screen"),
  };
  // "Writing the C3D frame count": POINT:FRAMES as an unsigned 16-bit count below 65535, as a
  // float from there, with POINT:LONG_FRAMES and the TRIAL group for readers that look there.
  if (frames < 65535) {
    point.parameters.push_back(Int16Param("FRAMES", static_cast<int>(frames), "3D frames", true));
  } else {
    point.parameters.push_back(
        FloatParam("FRAMES", static_cast<float>(frames), "3D frames (float: > 65534)", true));
    point.parameters.push_back(
        FloatParam("LONG_FRAMES", static_cast<float>(frames), "3D frames", true));
  }
  Group analog{"ANALOG", 2, "Analog parameters (none recorded)", {}};
  analog.parameters = {
      Int16Param("USED", 0, "Number of analog channels", true),
      FloatParam("RATE", 0.0f, "Analog sample rate (Hz)", true),
      FloatParam("GEN_SCALE", 1.0f, "General analog scale"),
      FloatArray("SCALE", {}, "Channel scales"),
      Int16Array("OFFSET", {}, "Channel offsets"),
      TextArray("LABELS", {}, "Channel labels"),
      TextArray("DESCRIPTIONS", {}, "Channel descriptions"),
      TextArray("UNITS", {}, "Channel units"),
  };
  // "TRIAL:ACTUAL_START_FIELD": 32-bit frame numbers as two unsigned words, low word first.
  const int last = static_cast<int>(frames);
  Group trial{"TRIAL", 3, "Frame range of the trial", {}};
  trial.parameters = {
      Int16Array("ACTUAL_START_FIELD", {1, 0}, "First frame (low word, high word)"),
      Int16Array("ACTUAL_END_FIELD", {last & 0xFFFF, last >> 16}, "Last frame (low, high)"),
      FloatParam("CAMERA_RATE", rate, "Frame rate (Hz)"),
  };
  Group manufacturer{"MANUFACTURER", 4, "Software that wrote the file", {}};
  manufacturer.parameters = {
      TextParam("COMPANY", "Large Volume TRACK", "Company"),
      TextParam("SOFTWARE", CleanText(options.software), "Software"),
      TextParam("VERSION", CleanText(options.software_version), "Software version"),
  };
  // Ours: what a lab needs to tie the file back to the recording.
  Group lvt{"LVT", 5, "Large Volume TRACK export details (docs/formats.md)", {}};
  lvt.parameters = {
      TextParam("FIRST_T_NS", std::to_string(motion.first_t_ns), "Lab time of frame 1 (ns)"),
      TextParam("UP_AXIS", options.up == UpAxis::kY ? "+Y" : "+Z", "Up axis of the 3D data"),
  };
  if (!motion.marker_ids.empty()) {
    lvt.parameters.push_back(Int16Array("MARKER_IDS", motion.marker_ids, "LED address per point"));
  }
  return {point, analog, trial, manufacturer, lvt};
}

// "Header Section": the 12-word record, then the event block with no events.
std::string HeaderBlock(const MotionTrajectories& motion, const Scaling& scaling, int data_start) {
  std::string out;
  AppendU8(out, kParameterBlock);
  AppendU8(out, kPointDataKey);
  AppendI16(out, static_cast<int>(motion.marker_labels.size()));  // word 2: points
  AppendI16(out, 0);                                              // word 3: analog per frame
  // Words 4-5: first and last frame, 16-bit; a longer trial is written 1..65535 and the true
  // range is in TRIAL ("Maintaining C3D frame count compatibility").
  AppendI16(out, 1);
  AppendI16(out, static_cast<int>(std::min<std::size_t>(motion.frames.size(), 65535)));
  AppendI16(out, 0);               // word 6: maximum interpolation gap; we never interpolate
  AppendF32(out, -scaling.scale);  // words 7-8
  AppendI16(out, data_start);      // word 9
  AppendI16(out, 0);               // word 10: analog samples per 3D frame
  AppendF32(out, static_cast<float>(motion.rate_hz));  // words 11-12
  out.resize(kBlockBytes, '\0');
  const std::size_t word150 = 2 * (150 - 1);
  out[word150] = static_cast<char>(kFourCharEventKey & 0xFF);
  out[word150 + 1] = static_cast<char>(kFourCharEventKey >> 8);
  return out;
}

IoStatus CheckLimits(const MotionTrajectories& motion, const std::string& target) {
  if (motion.marker_labels.size() > static_cast<std::size_t>(kC3dMaxPoints)) {
    return IoStatus::Error(target,
                           0,
                           0,
                           std::to_string(motion.marker_labels.size()) +
                               " trajectories: C3D POINT:LABELS holds at most " +
                               std::to_string(kC3dMaxPoints) + " (LABELS2 is not written)");
  }
  for (const std::string& label : motion.marker_labels) {
    if (label.size() > static_cast<std::size_t>(kC3dMaxLabelChars)) {
      return IoStatus::Error(target,
                             0,
                             0,
                             "marker label '" + label + "' is longer than " +
                                 std::to_string(kC3dMaxLabelChars) +
                                 " characters, the C3D label limit of this writer");
    }
  }
  if (motion.frames.size() > static_cast<std::size_t>(kC3dMaxFrames)) {
    return IoStatus::Error(target,
                           0,
                           0,
                           std::to_string(motion.frames.size()) + " frames: C3D holds at most " +
                               std::to_string(kC3dMaxFrames) + " here (POINT:FRAMES as a float)");
  }
  return IoStatus::Ok();
}

}  // namespace

IoStatus WriteC3d(const MotionTrajectories& motion,
                  const ExportOptions& options,
                  const std::filesystem::path& path) {
  const std::string target = path.string();
  IoStatus status = CheckMarkerExport(motion, options, target);
  if (status.ok) status = CheckLimits(motion, target);
  Scaling scaling;
  if (status.ok) status = ComputeScaling(motion, options, target, scaling);
  if (!status.ok) return status;

  // POINT:DATA_START lies inside the parameter section whose length decides it; its value does
  // not change the section's length, so measure with a placeholder first.
  const std::size_t parameter_bytes =
      4 + SerializeGroups(BuildGroups(motion, options, scaling, 0)).size();
  const std::size_t parameter_blocks = BlocksFor(parameter_bytes);
  if (parameter_blocks > 255) {
    return IoStatus::Error(target, 0, 0, "the C3D parameter section would exceed 255 blocks");
  }
  const int data_start = kParameterBlock + static_cast<int>(parameter_blocks);

  internal::StagedFile file(path);
  status = file.Open();
  if (!status.ok) return status;
  std::string& out = file.buffer();
  out += HeaderBlock(motion, scaling, data_start);
  // "Parameter header": bytes 1-2 are a legacy key, byte 3 the section's block count.
  AppendU8(out, 1);
  AppendU8(out, kPointDataKey);
  AppendU8(out, static_cast<unsigned>(parameter_blocks));
  AppendU8(out, kProcessorIntel);
  out += SerializeGroups(BuildGroups(motion, options, scaling, data_start));
  out.resize(kBlockBytes * static_cast<std::size_t>(data_start - 1), '\0');

  for (const std::vector<MarkerSample>& frame : motion.frames) {
    for (const MarkerSample& s : frame) {
      const Eigen::Vector3d p = s.present ? scaling.ToFile(s.position_m) : Eigen::Vector3d::Zero();
      for (int axis = 0; axis < 3; ++axis) AppendF32(out, static_cast<float>(p[axis]));
      AppendF32(out, ResidualWord(s, scaling));
    }
    file.Flush();
  }
  // "Description" (data section): the last block is filled with zeros.
  const std::size_t data_bytes = motion.frames.size() * motion.marker_labels.size() * 16;
  out.append(BlocksFor(data_bytes) * kBlockBytes - data_bytes, '\0');
  return file.Commit();
}

}  // namespace lvt::io
