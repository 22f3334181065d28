// The disk side of the recorder: a queue the DDS side fills without ever waiting on the disk,
// and one thread that writes the queue into MCAP files (chunks flushed at least every
// flush_interval, rotation by size or age). No DDS here, so it is tested and benchmarked with
// plain byte buffers (tests/recorder, bench_recorder).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mcap/writer.h"
#include "recorder_options.h"
#include "recording/recording_writer.h"

namespace lvt::recorder {

using RecordedChannel = recording::ChannelSpec;

struct ChannelCounts {
  std::uint64_t messages = 0;  // written to a file
  std::uint64_t bytes = 0;     // CDR bytes written
  std::uint64_t dropped = 0;   // refused: queue full, or the file could not be written
};

struct SinkProgress {
  std::vector<std::filesystem::path> files;  // every file opened so far, in order
  std::vector<ChannelCounts> channels;       // indexed like the channels given
  std::uint64_t queued_bytes = 0;            // waiting for the disk now
  std::uint64_t file_bytes = 0;              // written to all files
  std::string error;                         // the first write error, "" if none
};

class RecordingSink {
 public:
  // `session` is written into every file as the kSessionMetadata record, `lab_config_text`
  // (may be empty) as kLabConfigMetadata.
  RecordingSink(RecorderOptions options,
                std::vector<RecordedChannel> channels,
                std::map<std::string, std::string> session,
                std::string lab_config_text);
  ~RecordingSink();
  RecordingSink(const RecordingSink&) = delete;
  RecordingSink& operator=(const RecordingSink&) = delete;

  // Opens the first file and starts the writer thread. "" or what went wrong, naming the file.
  std::string Start();
  // Thread-safe and never waits on the disk. A message that does not fit the queue is
  // dropped and counted (ChannelCounts::dropped).
  void Push(std::size_t channel,
            std::int64_t log_time_ns,
            std::int64_t publish_time_ns,
            std::vector<std::uint8_t> cdr);
  // The DDS side's losses so far per channel (sample-lost + sample-rejected), written into
  // each file's totals when it closes; the sink adds its own drops.
  void ReportLost(const std::vector<std::uint64_t>& lost_per_channel);
  // Writes everything queued, then the last file's totals with `lost_per_channel`, and
  // closes. Idempotent. "" or the first write error.
  std::string Finish(const std::vector<std::uint64_t>& lost_per_channel);
  SinkProgress Progress() const;

 private:
  struct Pending {
    std::uint32_t channel = 0;
    std::int64_t log_time_ns = 0;
    std::int64_t publish_time_ns = 0;
    std::vector<std::uint8_t> cdr;
  };
  void Run();
  void WriteBatch(std::vector<Pending>& batch);
  bool OpenFile();
  void CloseFile();
  std::filesystem::path FilePath(int index) const;
  void FailWrite(const std::string& what);

  const RecorderOptions options_;
  const std::vector<RecordedChannel> channels_;
  const std::map<std::string, std::string> session_;
  const std::string lab_config_text_;

  // Writer-thread state.
  std::unique_ptr<recording::RecordingWriter> writer_;
  std::vector<std::uint32_t> sequence_;          // per channel, across files
  std::vector<std::uint64_t> messages_in_file_;  // per channel, this file
  std::chrono::steady_clock::time_point file_opened_;
  std::chrono::steady_clock::time_point last_flush_;
  int file_index_ = 0;
  bool failed_ = false;  // a file could not be opened or written: nothing more is written

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<Pending> queue_;
  std::uint64_t queued_bytes_ = 0;
  std::uint64_t current_file_bytes_ = 0;  // the open file's size, as of the last batch
  bool stop_ = false;
  bool finished_ = false;
  SinkProgress progress_;
  std::vector<std::uint64_t> lost_;  // DDS side, per channel
  std::thread thread_;
};

}  // namespace lvt::recorder
