// [services.recorder] (docs/recording.md "Configuration"): where the recorder writes, which
// topics, chunking, compression and rotation. Read without DDS, so `lvt check-config` and
// `lvt demo` use the same reader as the service.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "config/lab_config.h"
#include "mcap/writer.h"

namespace lvt::recorder {

struct RecorderOptions {
  // The recording's path. Without rotation it is the file; with rotation the files are
  // <stem>-001.mcap, <stem>-002.mcap, ... beside it. Default: <folder>/<lab name>-<UTC
  // start time>.mcap, folder `recordings` beside the lab file.
  std::filesystem::path output;
  // Topic names to record (docs/topics.md); empty = every topic of the contract.
  std::vector<std::string> topics;
  mcap::Compression compression = mcap::Compression::kZstd;
  // A chunk closes at this much message data (before compression) or at flush_interval,
  // whichever comes first: after a crash, at most one flush interval of data is lost.
  std::uint64_t chunk_size_bytes = 1 << 20;
  std::chrono::milliseconds flush_interval{500};
  // Rotation: a new file when the current one reaches either bound (0 = no bound).
  std::uint64_t rotate_bytes = 0;
  std::chrono::seconds rotate_after{0};
  // Messages waiting for the disk beyond this are dropped and counted as lost: a disk that
  // stalls must not make the recorder take all the machine's memory.
  std::uint64_t max_queue_bytes = std::uint64_t{256} << 20;
  bool rotation() const { return rotate_bytes > 0 || rotate_after.count() > 0; }
};

// Reads [services.recorder]; problems go to `errors` naming the key. `now_utc` names the
// default file.
RecorderOptions LoadRecorderOptions(const config::LabConfig& lab,
                                    std::vector<config::ConfigError>& errors,
                                    std::chrono::system_clock::time_point now_utc);

// For `lvt check-config`: the errors LoadRecorderOptions would report.
std::vector<config::ConfigError> CheckRecorderConfig(const config::LabConfig& lab);

// Every topic the recorder can record, in the order of dds::LVT_DDS_TOPICS.
const std::vector<std::string>& RecordableTopicNames();

}  // namespace lvt::recorder
