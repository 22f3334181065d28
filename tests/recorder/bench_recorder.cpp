// bench_recorder: what the recorder's disk side takes on this machine (docs/benchmarks.md),
// beside the raw disk write rate measured in the same run. Messages are CameraFrames of 32
// markers as the lab sends them (CDR from dds::EncodeCdr, values varying like a walk), pushed
// into a RecordingSink as fast as it accepts them, with no compression, lz4 and zstd.
// Figures only; nothing is asserted. Usage: bench_recorder [FOLDER] [MESSAGES]
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "../dds/fixture_samples.h"
#include "dds/cdr.h"
#include "recording/recording_writer.h"
#include "recording_sink.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// write(2) of 1 MiB blocks, then fdatasync: the disk itself, the ceiling for any recorder.
double RawWriteMbPerS(const fs::path& file, std::size_t total_bytes) {
  std::vector<char> block(1 << 20, 'x');
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return 0;
  const auto start = Clock::now();
  for (std::size_t done = 0; done < total_bytes; done += block.size())
    if (::write(fd, block.data(), block.size()) < 0) break;
  ::fdatasync(fd);
  const double s = Seconds(start);
  ::close(fd);
  fs::remove(file);
  return static_cast<double>(total_bytes) / 1e6 / s;
}

std::vector<std::vector<std::uint8_t>> Frames(std::size_t n) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<std::vector<std::uint8_t>> out;
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  for (std::size_t i = 0; i < n; ++i) {
    lvt::test::MakeFrame(1 + static_cast<int>(i % 4), i, markers, frame);
    markers.resize(32, markers.back());
    for (auto& m : markers) m.u_corrected_su += noise(rng);  // measured values do not repeat
    lvt::dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
    std::vector<std::uint8_t> bytes;
    (void)lvt::dds::EncodeCdr(frame, bytes);
    out.push_back(std::move(bytes));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path folder = argc > 1 ? fs::path(argv[1]) : fs::temp_directory_path();
  const std::size_t n = argc > 2 ? std::stoul(argv[2]) : 200000;
  const auto frames = Frames(n);
  std::size_t bytes = 0;
  for (const auto& f : frames) bytes += f.size();
  const double raw = RawWriteMbPerS(folder / "bench-recorder-raw.bin", bytes);
  std::printf("bench_recorder: %zu CameraFrames (32 markers, %.0f B each, %.1f MB) into %s\n", n,
              static_cast<double>(bytes) / static_cast<double>(n), bytes / 1e6, folder.c_str());
  std::printf("raw disk write (1 MiB blocks + fdatasync): %.0f MB/s\n\n", raw);
  std::printf("%-12s %12s %10s %10s %8s %14s\n", "compression", "messages/s", "MB/s in",
              "MB/s file", "ratio", "vs raw disk");
  for (const auto compression :
       {lvt::mcap::Compression::kNone, lvt::mcap::Compression::kLz4, lvt::mcap::Compression::kZstd}) {
    lvt::recorder::RecorderOptions options;
    options.output = folder / "bench-recorder.mcap";
    options.compression = compression;
    options.max_queue_bytes = std::uint64_t{4} << 30;  // measure the writer, not the bound
    lvt::recorder::RecordingSink sink(options,
                                      {*lvt::recording::ChannelForTopic("CameraFrame")}, {}, "");
    if (const std::string e = sink.Start(); !e.empty()) {
      std::printf("%s\n", e.c_str());
      return 1;
    }
    const auto start = Clock::now();
    for (std::size_t i = 0; i < n; ++i)
      sink.Push(0, static_cast<std::int64_t>(i) * 1000, static_cast<std::int64_t>(i) * 1000,
                frames[i]);
    (void)sink.Finish({0});
    const double s = Seconds(start);
    const double file_mb = static_cast<double>(sink.Progress().file_bytes) / 1e6;
    const std::string name(lvt::mcap::CompressionName(compression));
    std::printf("%-12s %12.0f %10.0f %10.0f %8.2f %13.2fx\n", name.empty() ? "none" : name.c_str(),
                static_cast<double>(n) / s, bytes / 1e6 / s, file_mb / s,
                static_cast<double>(bytes) / 1e6 / file_mb, (bytes / 1e6 / s) / raw);
    fs::remove(options.output);
  }
  return 0;
}
