// Writing a recording with this project's conventions (conventions.h, docs/recording.md): one
// channel per topic with its self-contained IDL schema, the session and lab-config metadata
// when the file opens, the totals when it closes. The recorder's disk thread and `lvt track`
// both write through it, so their files read the same.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mcap/writer.h"

namespace lvt::recording {

struct ChannelSpec {
  std::string topic;        // DDS topic name, also the MCAP channel topic
  std::string type_name;    // fully qualified IDL name, the MCAP schema name ("lvt::CameraFrame")
  std::string schema_text;  // self-contained IDL (SelfContainedIdlFor)
  std::string qos_profile;  // channel metadata (dds::ProfileName)
};

// The channel of topic type T (dds/topics.h).
template <typename T>
ChannelSpec ChannelFor();

// "CameraFrame, MirrorState" -> {"CameraFrame", "MirrorState"}: the topic lists of the
// recorder's `topics` key and of `--topics` options (trimmed, empty items dropped; the names
// are not checked here).
std::vector<std::string> SplitTopicList(std::string_view comma_separated);

// The spec of a topic by name; nullopt for a name that is not in the contract.
std::optional<ChannelSpec> ChannelForTopic(std::string_view topic);

class RecordingWriter {
 public:
  // Opens `path` (created or truncated) and writes the schemas, channels and metadata: the
  // kSessionMetadata record `session`, and kLabConfigMetadata when `lab_config_text` is not
  // empty. nullptr with *status naming the file and the problem.
  static std::unique_ptr<RecordingWriter> Open(const std::filesystem::path& path,
                                               mcap::WriterOptions options,
                                               const std::vector<ChannelSpec>& channels,
                                               const mcap::StringMap& session,
                                               const std::string& lab_config_text,
                                               mcap::Status* status);
  // `channel` indexes the specs given to Open.
  mcap::Status Write(std::size_t channel,
                     std::uint32_t sequence,
                     std::uint64_t log_time_ns,
                     std::uint64_t publish_time_ns,
                     std::span<const std::uint8_t> cdr);
  mcap::Status Flush() { return writer_->Flush(); }
  // Writes the kTotalsMetadata record (`totals` plus complete = true) and closes the file.
  mcap::Status Close(mcap::StringMap totals);
  std::uint64_t bytes_written() const { return writer_->bytes_written(); }
  const std::filesystem::path& path() const { return writer_->path(); }

 private:
  explicit RecordingWriter(std::unique_ptr<mcap::Writer> writer) : writer_(std::move(writer)) {}
  std::unique_ptr<mcap::Writer> writer_;
  std::vector<std::uint16_t> channel_ids_;
};

}  // namespace lvt::recording
