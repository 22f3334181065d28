// libFuzzer target for the MCAP reader (common/mcap/reader.h): any bytes go to the in-memory
// reader, which must open or refuse them and then iterate every record without crashing,
// leaking or reading out of bounds. Build by hand with clang (one line):
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -I common
//     tests/fuzz/mcap_reader_fuzz.cpp common/mcap/*.cpp -lzstd -llz4 -o mcap_reader_fuzz
// Inputs that once crashed it are kept in tests/fuzz/corpus/mcap/ and read by a unit test.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mcap/reader.h"

// Where the fuzz target leaves what it read, so the reads cannot be optimised away.
volatile std::uint64_t lvt_mcap_fuzz_sink = 0;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lvt::mcap;
  ReaderOptions options;
  // Small enough that a hostile size claim cannot exhaust the fuzzer's memory limit.
  options.max_chunk_uncompressed_bytes = std::uint64_t{8} << 20;
  Status status;
  const std::unique_ptr<Reader> reader =
      Reader::FromBytes(std::vector<std::uint8_t>(data, data + size), &status, options);
  if (!reader) return 0;
  std::uint64_t touched = reader->header().profile.size() + reader->problems().size();
  for (const auto& [id, schema] : reader->schemas()) touched += id + schema.data.size();
  for (const auto& [id, channel] : reader->channels()) touched += channel.metadata.size();
  for (const Metadata& m : reader->metadata()) touched += m.metadata.size();
  if (reader->statistics()) touched += reader->statistics()->channel_message_counts.size();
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
  lvt_mcap_fuzz_sink = touched;
  return 0;
}
