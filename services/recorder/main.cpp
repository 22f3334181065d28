// lvt-recorder: writes the lab's topics into MCAP files (docs/recording.md). All logic is in
// Recorder / RecordingSink; this only runs it under lvt::runtime.
#include <CLI/CLI.hpp>
#include <chrono>

#include "recorder.h"
#include "runtime/service.h"

namespace {

// Exit code when the recording misses samples (lost on the wire, dropped, or not written):
// a unit file or `lvt up` can tell "stopped, recording incomplete" from a crash.
constexpr int kExitRecordingIncomplete = 3;

}  // namespace

int main(int argc, char** argv) {
  lvt::runtime::ServiceInfo info;
  info.name = "recorder";
  info.description = "records every topic into MCAP files without losing a sample";
  std::string output;
  return lvt::runtime::RunService(
      argc,
      argv,
      info,
      [&](CLI::App& app) {
        app.add_option("--output", output, "recording file (overrides [services.recorder])");
      },
      [&](lvt::runtime::ServiceContext& ctx) {
        std::vector<lvt::config::ConfigError> errors;
        lvt::recorder::RecorderOptions options =
            lvt::recorder::LoadRecorderOptions(ctx.lab(), errors, std::chrono::system_clock::now());
        if (!errors.empty()) {
          for (const auto& e : errors) ctx.log().error("{}", e.ToString());
          return lvt::runtime::kExitConfig;
        }
        if (!output.empty()) options.output = output;
        lvt::recorder::Recorder recorder(ctx, options);
        if (const std::string error = recorder.Start(); !error.empty()) {
          ctx.log().error("{}", error);
          return lvt::runtime::kExitFailure;
        }
        ctx.SetRunning("recording to " + options.output.string());
        auto next_progress = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (!ctx.shutdown().stop_requested()) {
          recorder.Step(std::chrono::milliseconds(50));
          if (std::chrono::steady_clock::now() >= next_progress) {
            const auto s = recorder.Summary();
            ctx.log().info("{} messages, {:.1f} MB in {} file(s), {} lost",
                           s.messages(),
                           static_cast<double>(s.file_bytes) / 1e6,
                           s.files.size(),
                           s.lost());
            next_progress += std::chrono::seconds(10);
          }
        }
        const lvt::recorder::RecordingSummary summary = recorder.Finish();
        const auto summary_path = lvt::recorder::SummaryPath(options);
        if (const std::string e = lvt::recorder::WriteSummaryJson(summary, summary_path);
            !e.empty())
          ctx.log().error("{}", e);
        for (const auto& t : summary.topics) {
          if (t.lost() > 0)
            ctx.log().error("{}: {} recorded, {} lost (sample lost {}, rejected {}, dropped {})",
                            t.topic,
                            t.messages,
                            t.lost(),
                            t.sample_lost,
                            t.sample_rejected,
                            t.dropped);
        }
        if (!summary.error.empty()) ctx.log().error("recording error: {}", summary.error);
        ctx.log().info("recorded {} messages into {} file(s), {} lost; summary {}",
                       summary.messages(),
                       summary.files.size(),
                       summary.lost(),
                       summary_path.string());
        if (!summary.error.empty()) return lvt::runtime::kExitFailure;
        return summary.lost() > 0 ? kExitRecordingIncomplete : lvt::runtime::kExitOk;
      });
}
