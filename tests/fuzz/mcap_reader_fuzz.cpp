// libFuzzer target for recordings (tests/fuzz/README.md): any bytes go to
//  1. the in-memory MCAP reader (common/mcap/reader.h), which must open or refuse them and then
//     iterate every record (ForEachRecord) and every message (ForEachMessage) without crashing,
//     leaking or reading out of bounds;
//  2. lvt::recording::RecordingFile (common/recording/recording_file.h), which classifies the
//     channels against this build's topic contract; every message of a usable channel is then
//     decoded with lvt::dds::DecodeCdr into its topic type, which must refuse bad bytes.
// Built by tests/fuzz/CMakeLists.txt (-DLVT_FUZZ=ON); run with tests/fuzz/run.sh mcap_reader.
// Inputs that once crashed it are kept in tests/fuzz/regressions/mcap_reader/ and read, with
// the seed corpus, by tests/mcap/recovery_test.cpp.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dds/cdr.h"
#include "dds/topics.h"
#include "mcap/reader.h"
#include "recording/recording_file.h"

// Where the fuzz target leaves what it read, so the reads cannot be optimised away.
volatile std::uint64_t lvt_mcap_fuzz_sink = 0;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

// "lvt::CameraFrame" and "CameraFrame" name the same type (recording/idl_texts.h).
std::string_view ShortName(std::string_view type_name) {
  const std::size_t colon = type_name.rfind(':');
  return colon == std::string_view::npos ? type_name : type_name.substr(colon + 1);
}

using Decoder = std::function<std::uint64_t(std::span<const std::uint8_t>)>;

// One decoder per topic type of the contract, by its short name.
const std::map<std::string, Decoder, std::less<>>& Decoders() {
  static const auto* decoders = [] {
    auto* m = new std::map<std::string, Decoder, std::less<>>();
    lvt::dds::ForEachTopicType([&]<typename T>() {
      const dds_topic_descriptor_t* desc = lvt::dds::TopicTraits<T>::Descriptor();
      (*m)[std::string(ShortName(desc->m_typename))] = [](std::span<const std::uint8_t> cdr) {
        lvt::dds::DecodedSample<T> sample;
        const lvt::dds::Status status = sample.Decode(cdr);
        if (!status.ok()) return std::uint64_t{status.message().size()};
        // A decoded sample must encode again (it was validated against its type).
        std::vector<std::uint8_t> again;
        (void)lvt::dds::EncodeCdr(sample.get(), again);
        std::uint64_t touched = again.size();
        for (const std::uint8_t b : again) touched += b;
        return touched;
      };
    });
    return m;
  }();
  return *decoders;
}

std::uint64_t ReadContainer(const std::uint8_t* data, std::size_t size) {
  using namespace lvt::mcap;
  ReaderOptions options;
  // Small enough that a hostile size claim cannot exhaust the fuzzer's memory limit.
  options.max_chunk_uncompressed_bytes = std::uint64_t{8} << 20;
  Status status;
  const std::unique_ptr<Reader> reader =
      Reader::FromBytes(std::vector<std::uint8_t>(data, data + size), &status, options);
  if (!reader) return status.message.size();
  std::uint64_t touched = reader->header().profile.size() + reader->problems().size();
  for (const auto& [id, schema] : reader->schemas()) touched += id + schema.data.size();
  for (const auto& [id, channel] : reader->channels()) touched += channel.metadata.size();
  for (const Metadata& m : reader->metadata()) touched += m.metadata.size();
  if (reader->statistics()) touched += reader->statistics()->channel_message_counts.size();
  touched += reader->chunk_indexes().size();
  RecordVisitor visitor;
  visitor.on_schema = [&](const Schema& s) { touched += s.name.size(); };
  visitor.on_channel = [&](const Channel& c) { touched += c.topic.size(); };
  visitor.on_message = [&](const Channel& c, const MessageView& m) {
    // Read every byte so a span pointing outside the input is caught by the sanitizer.
    for (const std::uint8_t b : m.data) touched += b;
    touched += c.id;
    return true;
  };
  IterationReport report;
  (void)reader->ForEachRecord(visitor, &report);
  touched += report.messages + report.problems.size();
  // ForEachMessage has its own pass state; stop it early once, to cover stopping mid-chunk.
  std::uint64_t seen = 0;
  (void)reader->ForEachMessage([&](const Channel&, const MessageView& m) {
    touched += m.data.size();
    return ++seen < 3;
  });
  return touched;
}

std::uint64_t ReadRecording(const std::uint8_t* data, std::size_t size) {
  using namespace lvt::recording;
  std::string error;
  const std::unique_ptr<RecordingFile> file =
      RecordingFile::FromBytes(std::vector<std::uint8_t>(data, data + size), &error);
  if (!file) return error.size();
  std::uint64_t touched = file->LabConfigText().size();
  for (const RecordedTopic& t : file->topics()) touched += t.unusable_because.size() + t.messages;
  const auto& decoders = Decoders();
  (void)file->ForEach({}, [&](const RecordedTopic& topic, const lvt::mcap::MessageView& m) {
    const auto decoder = decoders.find(ShortName(topic.type_name));
    // A usable channel may still carry a struct of the contract that is no topic (RawMarker).
    if (decoder != decoders.end()) touched += decoder->second(m.data);
    return true;
  });
  return touched;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::uint64_t touched = ReadContainer(data, size);
  touched += ReadRecording(data, size);
  lvt_mcap_fuzz_sink = touched;
  return 0;
}
