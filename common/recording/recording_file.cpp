#include "recording/recording_file.h"

#include <algorithm>
#include <cctype>

#include "recording/conventions.h"
#include "recording/idl_texts.h"

namespace lvt::recording {
namespace {

// The IDL without comments, with each run of whitespace as one space.
std::string Normalised(std::string_view idl) {
  std::string out;
  out.reserve(idl.size());
  bool space = false;
  for (std::size_t i = 0; i < idl.size(); ++i) {
    if (idl.compare(i, 2, "//") == 0) {
      i = std::min(idl.find('\n', i), idl.size()) - 1;
      space = true;
      continue;
    }
    if (idl.compare(i, 2, "/*") == 0) {
      const std::size_t end = idl.find("*/", i + 2);
      i = end == std::string_view::npos ? idl.size() - 1 : end + 1;
      space = true;
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(idl[i]))) {
      space = true;
      continue;
    }
    if (space && !out.empty()) out += ' ';
    space = false;
    out += idl[i];
  }
  return out;
}

std::string Why(const mcap::Reader& reader, const mcap::Channel& channel, std::string& type) {
  if (channel.message_encoding != kMessageEncoding)
    return "message encoding \"" + channel.message_encoding + "\", not \"cdr\"";
  const auto schema = reader.schemas().find(channel.schema_id);
  if (schema == reader.schemas().end()) return "no schema";
  type = schema->second.name;
  if (schema->second.encoding != kSchemaEncoding)
    return "schema encoding \"" + schema->second.encoding + "\", not \"omgidl\"";
  const std::string_view ours = SelfContainedIdlFor(type);
  if (ours.empty()) return "type " + type + " is not in this build's topic contract";
  const std::string_view theirs(reinterpret_cast<const char*>(schema->second.data.data()),
                                schema->second.data.size());
  if (!SameIdl(ours, theirs))
    return "recorded with another version of " + type +
           " (its schema differs from this build's idl/): read it with the version that "
           "recorded it";
  return {};
}

}  // namespace

bool SameIdl(std::string_view a, std::string_view b) { return Normalised(a) == Normalised(b); }

RecordingFile::RecordingFile(std::unique_ptr<mcap::Reader> reader) : reader_(std::move(reader)) {
  ClassifyChannels();
}

std::unique_ptr<RecordingFile> RecordingFile::Open(const std::filesystem::path& path,
                                                   std::string* error) {
  mcap::Status status;
  std::unique_ptr<mcap::Reader> reader = mcap::Reader::Open(path, &status);
  if (reader == nullptr) {
    if (error != nullptr) *error = status.message;
    return nullptr;
  }
  return std::unique_ptr<RecordingFile>(new RecordingFile(std::move(reader)));
}

std::unique_ptr<RecordingFile> RecordingFile::FromBytes(std::vector<std::uint8_t> bytes,
                                                        std::string* error) {
  mcap::Status status;
  std::unique_ptr<mcap::Reader> reader = mcap::Reader::FromBytes(std::move(bytes), &status);
  if (reader == nullptr) {
    if (error != nullptr) *error = status.message;
    return nullptr;
  }
  return std::unique_ptr<RecordingFile>(new RecordingFile(std::move(reader)));
}

void RecordingFile::ClassifyChannels() {
  for (const auto& [id, channel] : reader_->channels()) {
    RecordedTopic t;
    t.channel_id = id;
    t.topic = channel.topic;
    t.unusable_because = Why(*reader_, channel, t.type_name);
    if (const auto& stats = reader_->statistics()) {
      const auto n = stats->channel_message_counts.find(id);
      if (n != stats->channel_message_counts.end()) t.messages = n->second;
    }
    topics_.push_back(std::move(t));
  }
}

const RecordedTopic* RecordingFile::FindTopic(std::string_view topic) const {
  for (const RecordedTopic& t : topics_)
    if (t.topic == topic) return &t;
  return nullptr;
}

const mcap::StringMap* RecordingFile::FindMetadata(std::string_view name) const {
  for (const mcap::Metadata& m : reader_->metadata())
    if (m.name == name) return &m.metadata;
  return nullptr;
}

std::string RecordingFile::LabConfigText() const {
  const mcap::StringMap* lab = FindMetadata(kLabConfigMetadata);
  if (lab == nullptr) return {};
  const auto text = lab->find("text");
  return text == lab->end() ? std::string() : text->second;
}

mcap::Status RecordingFile::ForEach(const std::vector<std::string>& topics,
                                    const Callback& fn,
                                    mcap::IterationReport* report) const {
  // Channel id -> topic, for the usable channels asked for.
  std::vector<const RecordedTopic*> by_id(65536, nullptr);
  for (const RecordedTopic& t : topics_) {
    const bool wanted =
        topics.empty() || std::find(topics.begin(), topics.end(), t.topic) != topics.end();
    if (wanted && t.usable()) by_id[t.channel_id] = &t;
  }
  return reader_->ForEachMessage(
      [&](const mcap::Channel& channel, const mcap::MessageView& message) {
        const RecordedTopic* t = by_id[channel.id];
        return t == nullptr ? true : fn(*t, message);
      },
      report);
}

}  // namespace lvt::recording
