#include "recording/recording_writer.h"

#include "dds/topics.h"
#include "recording/conventions.h"
#include "recording/idl_texts.h"

namespace lvt::recording {
namespace {

std::span<const std::uint8_t> Bytes(const std::string& text) {
  return {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
}

}  // namespace

template <typename T>
ChannelSpec ChannelFor() {
  const std::string type = dds::TopicTraits<T>::Descriptor()->m_typename;
  return {dds::TopicTraits<T>::kName,
          type,
          std::string(SelfContainedIdlFor(type)),
          std::string(dds::ProfileName(dds::TopicTraits<T>::kProfile))};
}

std::vector<std::string> SplitTopicList(std::string_view text) {
  std::vector<std::string> items;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    std::string_view item = text.substr(0, comma);
    text = comma == std::string_view::npos ? std::string_view() : text.substr(comma + 1);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (!item.empty()) items.emplace_back(item);
  }
  return items;
}

std::optional<ChannelSpec> ChannelForTopic(std::string_view topic) {
  std::optional<ChannelSpec> found;
  dds::ForEachTopicType([&]<typename T>() {
    if (topic == dds::TopicTraits<T>::kName) found = ChannelFor<T>();
  });
  return found;
}

#define LVT_RECORDING_CHANNEL_FOR(type, topic_name, profile) \
  template ChannelSpec ChannelFor<lvt_##type>();
LVT_DDS_TOPICS(LVT_RECORDING_CHANNEL_FOR)
#undef LVT_RECORDING_CHANNEL_FOR

std::unique_ptr<RecordingWriter> RecordingWriter::Open(const std::filesystem::path& path,
                                                       mcap::WriterOptions options,
                                                       const std::vector<ChannelSpec>& channels,
                                                       const mcap::StringMap& session,
                                                       const std::string& lab_config_text,
                                                       mcap::Status* status) {
  options.profile = kProfile;
  std::unique_ptr<mcap::Writer> writer = mcap::Writer::Open(path, std::move(options), status);
  if (writer == nullptr) return nullptr;
  std::unique_ptr<RecordingWriter> w(new RecordingWriter(std::move(writer)));
  for (const ChannelSpec& c : channels) {
    const std::uint16_t schema =
        w->writer_->AddSchema(c.type_name, kSchemaEncoding, Bytes(c.schema_text));
    const std::uint16_t channel = w->writer_->AddChannel(
        schema, c.topic, kMessageEncoding, {{kChannelQosProfileKey, c.qos_profile}});
    if (schema == 0 || channel == 0) {
      *status = w->writer_->status();
      return nullptr;
    }
    w->channel_ids_.push_back(channel);
  }
  mcap::Status s = w->writer_->WriteMetadata(kSessionMetadata, session);
  if (s.ok && !lab_config_text.empty())
    s = w->writer_->WriteMetadata(kLabConfigMetadata, {{"text", lab_config_text}});
  if (!s.ok) {
    *status = s;
    return nullptr;
  }
  return w;
}

mcap::Status RecordingWriter::Write(std::size_t channel,
                                    std::uint32_t sequence,
                                    std::uint64_t log_time_ns,
                                    std::uint64_t publish_time_ns,
                                    std::span<const std::uint8_t> cdr) {
  if (channel >= channel_ids_.size())
    return mcap::Status::Error(path().string() + ": no channel " + std::to_string(channel));
  return writer_->WriteMessage(channel_ids_[channel], sequence, log_time_ns, publish_time_ns, cdr);
}

mcap::Status RecordingWriter::Close(mcap::StringMap totals) {
  totals["complete"] = "true";
  const mcap::Status s = writer_->WriteMetadata(kTotalsMetadata, totals);
  const mcap::Status closed = writer_->Close();
  return s.ok ? closed : s;
}

}  // namespace lvt::recording
