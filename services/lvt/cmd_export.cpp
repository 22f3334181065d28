// `lvt export FILE.mcap --c3d/--trc/--csv OUT [--bodies OUT.csv]`: a recording's tracker
// output as the files a lab opens in its biomechanics tools (docs/formats.md "Exporting a
// recording"). recording::ReadMotion turns the recording into trajectories, the io writers
// write them; this file checks the options, reports progress and sums up.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "command_registry.h"
#include "io/c3d_writer.h"
#include "io/motion_csv.h"
#include "io/text_fields.h"
#include "io/trc_writer.h"
#include "recording/motion_from_recording.h"
#include "recording/recording_file.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

// Exit codes: 2 nothing (or not everything) was written; 3 every file was written but the
// recording had lost data before the export (cut off, damaged chunks, undecodable messages),
// so that a script does not take a partial take for a whole one.
constexpr int kExitFailed = 2;
constexpr int kExitDataLost = 3;

// Long recordings take a while to read twice; a line this often says it is moving.
constexpr auto kProgressInterval = std::chrono::seconds(2);

struct ExportRequest {
  std::string input;
  std::string c3d, trc, csv, bodies, summary, lab;
  bool z_up = false;
  std::string units = "mm";
  std::optional<double> from_s, to_s;
};

struct Output {
  const char* kind = "";
  std::string path = {};
};

std::vector<Output> Outputs(const ExportRequest& r) {
  std::vector<Output> out;
  for (const Output& o : {Output{"c3d", r.c3d},
                          Output{"trc", r.trc},
                          Output{"csv", r.csv},
                          Output{"bodies", r.bodies}})
    if (!o.path.empty()) out.push_back(o);
  return out;
}

// A path that cannot be resolved (no permission) is compared as given.
fs::path Resolved(const std::string& path) {
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(path, ec);
  return ec ? fs::path(path) : resolved;
}

// Why the request cannot run ("" when it can): checked before the recording is read, so a
// typo costs nothing on an hour-long file.
std::string CheckRequest(const ExportRequest& r) {
  const std::vector<Output> outputs = Outputs(r);
  if (outputs.empty()) return "give at least one output: --c3d, --trc, --csv or --bodies";
  if (r.from_s && !(*r.from_s >= 0.0)) return "--from must be >= 0 s";
  if (r.from_s && r.to_s && !(*r.to_s > *r.from_s)) return "--to must be after --from";
  if (r.to_s && !(*r.to_s >= 0.0)) return "--to must be >= 0 s";
  std::vector<fs::path> seen = {Resolved(r.input)};
  for (const Output& o : outputs) {
    const fs::path p = Resolved(o.path);
    if (std::find(seen.begin(), seen.end(), p) != seen.end())
      return o.path + " is given twice (or is the recording itself)";
    seen.push_back(p);
  }
  return {};
}

// The bodies of --lab; error text when the file cannot give them.
std::optional<std::vector<config::BodyConfig>> LabOption(const std::string& path,
                                                         std::string& error) {
  std::string text;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    error = path + ": file not found";
    return std::nullopt;
  }
  if (const io::IoStatus read = io::ReadWholeFile(path, text); !read.ok) {
    error = read.ToString();
    return std::nullopt;
  }
  const fs::path folder = fs::path(path).parent_path();
  recording::LabBodies lab =
      recording::ParseLabBodies(text, path, folder.empty() ? fs::path(".") : folder);
  if (!lab.error.empty()) {
    error = lab.error;
    return std::nullopt;
  }
  return std::move(lab.bodies);
}

ordered_json SummaryJson(const ExportRequest& r, const recording::MotionFromRecording& m) {
  ordered_json j;
  j["file"] = r.input;
  j["complete"] = m.complete;
  j["outputs"] = ordered_json::object();
  for (const Output& o : Outputs(r)) j["outputs"][o.kind] = o.path;
  j["units"] = r.units;
  j["up_axis"] = r.z_up ? "z" : "y";
  if (r.from_s) j["from_s"] = *r.from_s;
  if (r.to_s) j["to_s"] = *r.to_s;
  j["frames"] = m.motion.frames.size();
  j["empty_frames"] = m.empty_frames;
  j["instants"] = m.instants;
  j["duplicate_instants"] = m.duplicate_instants;
  j["rate_hz"] = m.rate_hz;
  j["median_step_ns"] = m.median_step_ns;
  j["first_t_ns"] = m.motion.first_t_ns;
  j["labels_from"] = m.labels_from;
  j["trajectories"] = m.motion.marker_labels.size();
  j["labels"] = m.motion.marker_labels;
  j["gaps"] = ordered_json::object();
  for (std::size_t i = 0; i < m.gaps.size(); ++i) j["gaps"][m.motion.marker_labels[i]] = m.gaps[i];
  j["markers_flagged_as_gaps"] = m.markers_flagged_as_gaps;
  j["bodies"] = ordered_json::array();
  for (const recording::BodySummary& b : m.bodies)
    j["bodies"].push_back(
        {{"name", b.name}, {"valid_frames", b.valid_frames}, {"invalid_frames", b.invalid_frames}});
  j["messages_read"] = m.messages_read;
  j["warnings"] = m.warnings;
  j["notes"] = m.notes;
  return j;
}

void PrintSummary(const ExportRequest& r, const recording::MotionFromRecording& m) {
  const std::size_t frames = m.motion.frames.size();
  std::size_t gaps = 0;
  for (const std::size_t g : m.gaps) gaps += g;
  std::cout << "lvt export: " << r.input << " ->";
  for (const Output& o : Outputs(r)) std::cout << " " << o.path;
  std::cout << "\n  " << frames << " frames at " << std::fixed << std::setprecision(3) << m.rate_hz
            << " Hz (" << static_cast<double>(frames - 1) / m.rate_hz << " s), " << m.empty_frames
            << " empty (instant not in the recording), " << m.duplicate_instants
            << " duplicate instants left out\n"
            << "  " << m.motion.marker_labels.size() << " trajectories, labels from "
            << (m.labels_from.empty()       ? "marker ids"
                : m.labels_from == "option" ? r.lab
                                            : "the recording's lab config")
            << "; " << gaps << " gaps in all, " << m.markers_flagged_as_gaps
            << " flagged points left out as gaps\n";
  if (!m.bodies.empty()) {
    std::cout << "  " << m.bodies.size() << " bodies (valid frames):";
    for (const recording::BodySummary& b : m.bodies)
      std::cout << " " << b.name << " " << b.valid_frames;
    std::cout << "\n";
  }
}

io::IoStatus Write(const Output& o,
                   const io::MotionTrajectories& motion,
                   const io::ExportOptions& options) {
  const std::string kind = o.kind;
  if (kind == "c3d") return io::WriteC3d(motion, options, o.path);
  if (kind == "trc") return io::WriteTrc(motion, options, o.path);
  if (kind == "csv") return io::WriteMarkerCsv(motion, options, o.path);
  return io::WriteBodyCsv(motion, options, o.path);
}

recording::MotionFromRecording Read(const recording::RecordingFile& file,
                                    const ExportRequest& r,
                                    std::optional<std::vector<config::BodyConfig>> bodies) {
  recording::MotionReadOptions options;
  options.bodies = std::move(bodies);
  options.read_poses = !r.bodies.empty();
  options.from_s = r.from_s;
  options.to_s = r.to_s;
  auto last = std::chrono::steady_clock::now();
  options.progress = [&](int pass, std::uint64_t messages) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last < kProgressInterval) return;
    last = now;
    std::cerr << "lvt export: " << r.input << ": pass " << pass << " of 2, " << messages
              << " messages read\n";
  };
  return recording::ReadMotion(file, options);
}

int Run(const ExportRequest& r) {
  if (const std::string why = CheckRequest(r); !why.empty()) {
    std::cerr << "lvt export: " << why << "\n";
    return kExitFailed;
  }
  std::optional<std::vector<config::BodyConfig>> bodies;
  if (!r.lab.empty()) {
    std::string error;
    bodies = LabOption(r.lab, error);
    if (!bodies) {
      std::cerr << "lvt export: --lab " << error << "\n";
      return kExitFailed;
    }
  }
  std::string error;
  const auto file = recording::RecordingFile::Open(r.input, &error);
  if (file == nullptr) {
    std::cerr << "lvt export: " << error << "\n";
    return kExitFailed;
  }
  const recording::MotionFromRecording m = Read(*file, r, std::move(bodies));
  for (const std::string& w : m.warnings) std::cerr << "lvt export: warning: " << w << "\n";
  for (const std::string& n : m.notes) std::cerr << "lvt export: note: " << n << "\n";
  if (!m.ok()) {
    std::cerr << "lvt export: " << m.error << "\n";
    return kExitFailed;
  }
  const bool markers_wanted = !r.c3d.empty() || !r.trc.empty() || !r.csv.empty();
  if (markers_wanted && m.motion.marker_labels.empty()) {
    std::cerr << "lvt export: " << r.input << ": no marker of its " << m.instants
              << " instants has quality OK or EXTRAPOLATED: nothing to export\n";
    return kExitFailed;
  }
  if (!r.bodies.empty() && m.motion.body_names.empty()) {
    std::cerr << "lvt export: " << r.input
              << " has no RigidBodyPose messages for --bodies (does the lab define [[body]]?)\n";
    return kExitFailed;
  }
  io::ExportOptions options;
  options.up = r.z_up ? io::UpAxis::kZ : io::UpAxis::kY;
  options.units = r.units;
  options.software_version = LVT_VERSION;
  int code = m.warnings.empty() ? 0 : kExitDataLost;
  for (const Output& o : Outputs(r)) {
    const io::IoStatus s = Write(o, m.motion, options);
    if (!s.ok) {
      std::cerr << "lvt export: " << s.ToString() << "\n";
      code = kExitFailed;
    }
  }
  if (code == kExitFailed) return code;
  PrintSummary(r, m);
  if (!r.summary.empty()) {
    std::ofstream out(r.summary);
    // Body names come from the recording's bytes: invalid UTF-8 must not throw here.
    out << SummaryJson(r, m).dump(2, ' ', false, ordered_json::error_handler_t::replace) << "\n";
    if (!out.flush()) {
      std::cerr << "lvt export: cannot write " << r.summary << "\n";
      return kExitFailed;
    }
  }
  return code;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(export, [](CLI::App& app) {
  app.description("write a recording's markers and poses as C3D, TRC and CSV (docs/formats.md)");
  auto r = std::make_shared<lvt::cli::ExportRequest>();
  app.add_option("FILE", r->input, "recording (.mcap)")->required();
  app.add_option("--c3d", r->c3d, "marker trajectories as C3D");
  app.add_option("--trc", r->trc, "marker trajectories as OpenSim TRC");
  app.add_option("--csv", r->csv, "marker trajectories (with residuals, lab time) as CSV");
  app.add_option("--bodies", r->bodies, "rigid-body poses as CSV");
  app.add_flag("--z-up", r->z_up, "keep the lab's +z up (default: +y up, as OpenSim)");
  app.add_option("--units", r->units, "length unit of the files")
      ->capture_default_str()
      ->check(CLI::IsMember({"mm", "m"}));
  app.add_option("--lab",
                 r->lab,
                 "lab config whose [[body]] sections label the markers (default: "
                 "the one stored in the recording)");
  app.add_option("--from", r->from_s, "first instant to export, s after the recording's first");
  app.add_option("--to", r->to_s, "last instant to export, s after the recording's first");
  app.add_option("--summary", r->summary, "also write the summary as JSON to this file");
  return [r] { return lvt::cli::Run(*r); };
});
