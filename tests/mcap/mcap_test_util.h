// Helpers shared by the MCAP tests: temporary folders, whole-file I/O, collecting messages,
// and a little-endian field reader and a bit-by-bit CRC-32 that do not use lvt::mcap, so the
// tests can check the writer's bytes against the specification independently.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "mcap/reader.h"
#include "mcap/writer.h"

namespace lvt::mcap::test {

// A fresh folder under the test temp dir, removed with its files at the end of the test.
class TempFolder {
 public:
  TempFolder() {
    std::string pattern = (std::filesystem::path(testing::TempDir()) / "lvt-mcap-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) ADD_FAILURE() << "mkdtemp failed for " << pattern;
    path_ = pattern;
  }
  ~TempFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::vector<std::uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void WriteBytes(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// A message as written, or as read back (channel by topic, as ids are the reader's).
struct TestMessage {
  std::string topic;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::vector<std::uint8_t> data;
  bool operator==(const TestMessage&) const = default;
};

inline std::ostream& operator<<(std::ostream& os, const TestMessage& m) {
  return os << m.topic << "#" << m.sequence << "@" << m.log_time_ns << "(" << m.data.size()
            << " bytes)";
}

inline std::vector<TestMessage> ReadAll(const Reader& reader,
                                        Status* status = nullptr,
                                        IterationReport* report = nullptr) {
  std::vector<TestMessage> out;
  const Status s = reader.ForEachMessage(
      [&](const Channel& channel, const MessageView& m) {
        out.push_back(TestMessage{channel.topic,
                                  m.sequence,
                                  m.log_time_ns,
                                  m.publish_time_ns,
                                  std::vector<std::uint8_t>(m.data.begin(), m.data.end())});
        return true;
      },
      report);
  if (status != nullptr) *status = s;
  return out;
}

// Writes `messages` (topics "/a", "/b", "/c" on two schemas) and closes the file.
struct SampleFile {
  std::vector<TestMessage> messages;
  std::uint32_t chunks = 0;
};

inline std::vector<TestMessage> MakeMessages(std::size_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const char* topics[] = {"/a", "/b", "/c"};
  std::vector<TestMessage> messages;
  for (std::size_t i = 0; i < count; ++i) {
    TestMessage m;
    m.topic = topics[rng() % 3];
    m.sequence = static_cast<std::uint32_t>(i);
    m.log_time_ns = 1'000'000'000ull + i * 1000 + rng() % 500;  // not monotonic across i
    m.publish_time_ns = m.log_time_ns - rng() % 100;
    m.data.resize(rng() % 300);
    for (std::uint8_t& b : m.data) b = static_cast<std::uint8_t>(rng() % 7);  // compressible
    messages.push_back(std::move(m));
  }
  return messages;
}

inline SampleFile WriteSample(const std::filesystem::path& path,
                              const WriterOptions& options,
                              std::size_t count,
                              std::uint32_t seed = 1) {
  SampleFile sample;
  sample.messages = MakeMessages(count, seed);
  Status status;
  std::unique_ptr<Writer> writer = Writer::Open(path, options, &status);
  EXPECT_TRUE(status.ok) << status.message;
  if (!writer) return sample;
  const std::uint8_t schema_text[] = {'i', 'n', 't', '3', '2', ' ', 'x'};
  const std::uint16_t s1 = writer->AddSchema("lvt/A", "ros2msg", schema_text);
  const std::uint16_t s2 = writer->AddSchema("lvt/B", "", {});
  EXPECT_TRUE(writer->WriteMetadata("sample", {{"seed", std::to_string(seed)}}).ok);
  std::map<std::string, std::uint16_t> ids;
  ids["/a"] = writer->AddChannel(s1, "/a", "cdr", {{"qos", "reliable"}});
  ids["/b"] = writer->AddChannel(s2, "/b", "cdr");
  ids["/c"] = writer->AddChannel(s1, "/c", "cdr", {{"k", "v"}, {"unit", "3"}});
  for (const TestMessage& m : sample.messages) {
    const Status s =
        writer->WriteMessage(ids[m.topic], m.sequence, m.log_time_ns, m.publish_time_ns, m.data);
    EXPECT_TRUE(s.ok) << s.message;
  }
  const Status closed = writer->Close();
  EXPECT_TRUE(closed.ok) << closed.message;
  sample.chunks = writer->chunk_count();
  return sample;
}

// ---- Independent of lvt::mcap: the spec's serialization read by hand ----

inline std::uint64_t Le(std::span<const std::uint8_t> b, std::size_t at, int width) {
  std::uint64_t v = 0;
  for (int i = width - 1; i >= 0; --i) v = v << 8 | b[at + static_cast<std::size_t>(i)];
  return v;
}

// CRC-32/ISO-HDLC bit by bit, straight from the polynomial.
inline std::uint32_t BitwiseCrc32(std::span<const std::uint8_t> data) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::uint8_t byte : data) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

// Top-level records of [begin, end): opcode, offset, content offset and length.
struct TopRecord {
  std::uint8_t opcode = 0;
  std::size_t offset = 0;
  std::size_t content = 0;
  std::size_t length = 0;
};

inline std::vector<TopRecord> SplitRecords(std::span<const std::uint8_t> b,
                                           std::size_t begin,
                                           std::size_t end) {
  std::vector<TopRecord> out;
  std::size_t at = begin;
  while (at + 9 <= end) {
    const std::size_t length = Le(b, at + 1, 8);
    if (length > end - at - 9) break;
    out.push_back(TopRecord{b[at], at, at + 9, length});
    at += 9 + length;
  }
  EXPECT_EQ(at, end) << "records do not fill the section exactly";
  return out;
}

}  // namespace lvt::mcap::test
