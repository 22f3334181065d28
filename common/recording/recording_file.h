// A recording opened for reading (docs/recording.md): the MCAP container plus what this
// project put in it, i.e. which channels carry which topic of the contract, whether each
// channel's schema is the contract this build was compiled with, the lab config and session
// metadata. Replay, `lvt track`, `lvt export` and `lvt record` all read through it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mcap/reader.h"

namespace lvt::recording {

struct RecordedTopic {
  std::uint16_t channel_id = 0;
  std::string topic;      // the channel's topic (a DDS topic name)
  std::string type_name;  // its schema name, e.g. "lvt::CameraFrame"
  // Empty when this build can decode the channel; else why not (not CDR, not omgidl, a type
  // this build does not know, or a schema that differs from this build's contract: @final
  // types decoded against another version's layout would give wrong values, not an error).
  std::string unusable_because;
  std::uint64_t messages = 0;  // from the Statistics record (0 when the summary is missing)
  bool usable() const { return unusable_because.empty(); }
};

// Schema texts compare equal when they define the same IDL: comments and whitespace aside.
bool SameIdl(std::string_view a, std::string_view b);

class RecordingFile {
 public:
  // nullptr with *error naming the file and what is wrong when it cannot be read or is not
  // MCAP. A cut-off or damaged MCAP file opens (container().recovered()).
  static std::unique_ptr<RecordingFile> Open(const std::filesystem::path& path, std::string* error);
  static std::unique_ptr<RecordingFile> FromBytes(std::vector<std::uint8_t> bytes,
                                                  std::string* error);

  const mcap::Reader& container() const { return *reader_; }
  const std::vector<RecordedTopic>& topics() const { return topics_; }
  const RecordedTopic* FindTopic(std::string_view topic) const;
  // The first metadata record of that name (conventions.h), if any.
  const mcap::StringMap* FindMetadata(std::string_view name) const;
  // The lab config text the services ran with ("" when the recording has none).
  std::string LabConfigText() const;

  // Calls fn for each message of the usable channels whose topic is in `topics` (every
  // usable channel when empty), in file order. As mcap::Reader::ForEachMessage.
  using Callback = std::function<bool(const RecordedTopic&, const mcap::MessageView&)>;
  mcap::Status ForEach(const std::vector<std::string>& topics,
                       const Callback& fn,
                       mcap::IterationReport* report = nullptr) const;

 private:
  explicit RecordingFile(std::unique_ptr<mcap::Reader> reader);
  void ClassifyChannels();

  std::unique_ptr<mcap::Reader> reader_;
  std::vector<RecordedTopic> topics_;
};

}  // namespace lvt::recording
