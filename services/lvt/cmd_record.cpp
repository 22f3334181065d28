// `lvt record info FILE [--json]`, `lvt record repair FILE [--output OUT]` and `lvt record cut
// FILE --output OUT [--topics A,B] [--from S] [--to S]`: what a recording holds
// (docs/recording.md "Reading a recording"), a rebuilt summary for a file the recorder did not
// close (crash, SIGKILL, power loss), and a part of a recording as a new one.
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "command_registry.h"
#include "mcap/repair.h"
#include "recording/conventions.h"
#include "recording/recording_file.h"
#include "recording/recording_writer.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

// Counts and time span per topic, by reading every message (the Statistics record is absent
// from a file that was cut off, and a damaged chunk must show in the counts).
struct TopicCount {
  std::uint64_t messages = 0;
  std::uint64_t bytes = 0;
  std::uint64_t first_ns = 0;
  std::uint64_t last_ns = 0;
};

ordered_json Describe(const lvt::recording::RecordingFile& file, int& exit_code) {
  const lvt::mcap::Reader& mcap = file.container();
  std::map<std::uint16_t, TopicCount> counts;
  lvt::mcap::IterationReport report;
  (void)mcap.ForEachMessage(
      [&](const lvt::mcap::Channel& channel, const lvt::mcap::MessageView& m) {
        TopicCount& c = counts[channel.id];
        if (c.messages == 0) c.first_ns = m.log_time_ns;
        ++c.messages;
        c.bytes += m.data.size();
        c.last_ns = m.log_time_ns;
        return true;
      },
      &report);
  ordered_json j;
  j["file"] = mcap.source_name();
  j["bytes"] = mcap.size_bytes();
  j["profile"] = mcap.header().profile;
  j["library"] = mcap.header().library;
  j["indexed"] = mcap.indexed();
  j["complete"] = file.FindMetadata(lvt::recording::kTotalsMetadata) != nullptr;
  j["problems"] = ordered_json::array();
  for (const auto& p : mcap.problems())
    j["problems"].push_back({{"offset", p.offset}, {"what", p.what}});
  for (const auto& p : report.problems)
    j["problems"].push_back({{"offset", p.offset}, {"what", p.what}});
  j["chunks_read"] = report.chunks_read;
  j["chunks_skipped"] = report.chunks_skipped;
  ordered_json topics = ordered_json::array();
  for (const lvt::recording::RecordedTopic& t : file.topics()) {
    const TopicCount c = counts[t.channel_id];
    const double span_s = static_cast<double>(c.last_ns - c.first_ns) * 1e-9;
    ordered_json e = {{"topic", t.topic},
                      {"type", t.type_name},
                      {"messages", c.messages},
                      {"bytes", c.bytes},
                      {"rate_hz", c.messages > 1 && span_s > 0 ? (c.messages - 1) / span_s : 0.0}};
    if (!t.usable()) e["unusable_because"] = t.unusable_because;
    topics.push_back(e);
  }
  j["topics"] = topics;
  if (const auto* totals = file.FindMetadata(lvt::recording::kTotalsMetadata))
    j["totals"] = *totals;
  if (const auto* session = file.FindMetadata(lvt::recording::kSessionMetadata))
    j["session"] = *session;
  exit_code = (report.chunks_skipped > 0 || mcap.recovered()) ? 1 : 0;
  return j;
}

void PrintDescription(const ordered_json& j) {
  std::cout << j["file"].get<std::string>() << ": " << j["bytes"] << " bytes, "
            << (j["indexed"].get<bool>() ? "indexed" : "no usable summary (scanned)") << ", "
            << (j["complete"].get<bool>() ? "closed by the recorder"
                                          : "not closed by the recorder (cut off?)")
            << "\n";
  if (j.contains("session")) {
    const auto& s = j["session"];
    std::cout << "  lab " << s.value("lab", "?") << ", recorded on " << s.value("host", "?")
              << " by lvt " << s.value("software_version", "?") << "\n";
  }
  std::cout << "  " << std::left << std::setw(18) << "topic" << std::right << std::setw(10)
            << "messages" << std::setw(12) << "rate (Hz)" << std::setw(12) << "MB"
            << "\n";
  for (const auto& t : j["topics"]) {
    std::cout << "  " << std::left << std::setw(18) << t["topic"].get<std::string>() << std::right
              << std::setw(10) << t["messages"].get<std::uint64_t>() << std::setw(12) << std::fixed
              << std::setprecision(1) << t["rate_hz"].get<double>() << std::setw(12)
              << std::setprecision(2) << t["bytes"].get<double>() / 1e6 << "\n";
    if (t.contains("unusable_because"))
      std::cout << "    not decodable here: " << t["unusable_because"].get<std::string>() << "\n";
  }
  for (const auto& p : j["problems"])
    std::cout << "  problem at byte " << p["offset"] << ": " << p["what"].get<std::string>()
              << "\n";
  if (!j["complete"].get<bool>() || !j["problems"].empty())
    std::cout << "  repair: lvt record repair " << j["file"].get<std::string>() << "\n";
}

int RunInfo(const std::string& path, bool as_json) {
  std::string error;
  const auto file = lvt::recording::RecordingFile::Open(path, &error);
  if (file == nullptr) {
    std::cerr << "lvt record info: " << error << "\n";
    return 2;
  }
  int code = 0;
  const ordered_json j = Describe(*file, code);
  if (as_json)
    std::cout << j.dump(2) << "\n";
  else
    PrintDescription(j);
  return code;
}

int RunRepair(const std::string& path, std::string output) {
  if (output.empty()) {
    const fs::path in(path);
    output =
        (in.parent_path() / (in.stem().string() + "-repaired" + in.extension().string())).string();
  }
  if (fs::exists(output)) {
    std::cerr << "lvt record repair: " << output << " exists; give another --output\n";
    return 2;
  }
  lvt::mcap::RepairReport report;
  const lvt::mcap::Status s = lvt::mcap::Repair(path, output, &report);
  if (!s.ok) {
    std::cerr << "lvt record repair: " << s.message << "\n";
    return 2;
  }
  std::cout << "lvt record repair: " << output << ": " << report.messages << " messages kept";
  if (report.chunks_skipped > 0)
    std::cout << ", " << report.chunks_skipped << " damaged chunks left out";
  std::cout << "\n";
  return 0;
}

struct CutOptions {
  std::string path;
  std::string output;
  std::string topics;  // comma-separated; empty = every decodable channel
  double from_s = 0;
  double to_s = 1e12;
};

// A shorter recording: the chosen topics between from_s and to_s (seconds after the first
// message), with the source's session and lab config, e.g. a test recording cut from a run.
int RunCut(const CutOptions& o) {
  std::string error;
  const auto file = lvt::recording::RecordingFile::Open(o.path, &error);
  if (file == nullptr) {
    std::cerr << "lvt record cut: " << error << "\n";
    return 2;
  }
  const std::vector<std::string> wanted = lvt::recording::SplitTopicList(o.topics);
  std::vector<lvt::recording::ChannelSpec> specs;
  std::map<std::string, std::size_t> channel_of;
  for (const lvt::recording::RecordedTopic& t : file->topics()) {
    const bool asked =
        wanted.empty() || std::find(wanted.begin(), wanted.end(), t.topic) != wanted.end();
    if (!asked || !t.usable()) continue;
    channel_of[t.topic] = specs.size();
    specs.push_back(*lvt::recording::ChannelForTopic(t.topic));
  }
  for (const std::string& t : wanted) {
    if (!channel_of.count(t)) {
      std::cerr << "lvt record cut: " << o.path << ": no decodable channel " << t << "\n";
      return 2;
    }
  }
  lvt::mcap::StringMap session;
  if (const auto* s = file->FindMetadata(lvt::recording::kSessionMetadata)) session = *s;
  session["cut_from"] = o.path;
  lvt::mcap::Status status;
  auto out = lvt::recording::RecordingWriter::Open(
      o.output, {}, specs, session, file->LabConfigText(), &status);
  if (out == nullptr) {
    std::cerr << "lvt record cut: " << status.message << "\n";
    return 2;
  }
  std::optional<std::uint64_t> first_ns;
  std::vector<std::uint32_t> sequence(specs.size(), 0);
  lvt::mcap::StringMap totals;
  const lvt::mcap::Status read = file->ForEach(
      {}, [&](const lvt::recording::RecordedTopic& t, const lvt::mcap::MessageView& m) {
        if (!first_ns) first_ns = m.log_time_ns;
        const double at_s = static_cast<double>(m.log_time_ns - *first_ns) * 1e-9;
        const auto c = channel_of.find(t.topic);
        if (c == channel_of.end() || at_s < o.from_s || at_s > o.to_s) return at_s <= o.to_s;
        status =
            out->Write(c->second, sequence[c->second]++, m.log_time_ns, m.publish_time_ns, m.data);
        return status.ok;
      });
  for (const auto& [topic, c] : channel_of)
    totals[topic + ".messages"] = std::to_string(sequence[c]);
  const lvt::mcap::Status closed = out->Close(totals);
  for (const lvt::mcap::Status& s : {status, read, closed}) {
    if (!s.ok) {
      std::cerr << "lvt record cut: " << s.message << "\n";
      return 2;
    }
  }
  std::cout << "lvt record cut: " << o.output << ":";
  for (const auto& [topic, c] : channel_of) std::cout << " " << topic << " " << sequence[c];
  std::cout << "\n";
  return 0;
}

}  // namespace

LVT_REGISTER_COMMAND(record, [](CLI::App& app) {
  app.description("inspect or repair a recording (MCAP) made by lvt-recorder");
  app.require_subcommand(1);
  auto path = std::make_shared<std::string>();
  auto output = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  CLI::App* info = app.add_subcommand("info", "channels, counts, rates, problems of a recording");
  info->add_option("FILE", *path, "recording (.mcap)")->required();
  info->add_flag("--json", *as_json, "print JSON instead of a table");
  CLI::App* repair = app.add_subcommand(
      "repair", "rewrite a cut-off or damaged recording with a complete summary");
  repair->add_option("FILE", *path, "recording (.mcap)")->required();
  repair->add_option("--output", *output, "repaired file (default FILE-repaired.mcap)");
  auto cut = std::make_shared<CutOptions>();
  CLI::App* cut_app =
      app.add_subcommand("cut", "copy some topics over a time window into a new recording");
  cut_app->add_option("FILE", cut->path, "recording (.mcap)")->required();
  cut_app->add_option("--output", cut->output, "new recording (.mcap)")->required();
  cut_app->add_option("--topics", cut->topics, "comma-separated topics (default: all)");
  cut_app->add_option("--from", cut->from_s, "seconds after the first message")
      ->check(CLI::Range(0.0, 1e9));
  cut_app->add_option("--to", cut->to_s, "seconds after the first message")
      ->check(CLI::Range(0.0, 1e12));
  return [=]() {
    if (info->parsed()) return RunInfo(*path, *as_json);
    if (cut_app->parsed()) return RunCut(*cut);
    return RunRepair(*path, *output);
  };
});
