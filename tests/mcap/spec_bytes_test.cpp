// The writer's bytes checked against the specification (https://mcap.dev/spec) by a parser
// written here from the spec's tables, not by lvt::mcap::Reader; and the reader fed files built
// by hand from the spec (loose messages, private and unknown records, definitions in chunks).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "mcap_test_util.h"

namespace lvt::mcap {
namespace {

using test::BitwiseCrc32;
using test::Le;
using test::SplitRecords;
using test::TempFolder;
using test::TopRecord;

const std::uint8_t kSpecMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

std::string StringAt(std::span<const std::uint8_t> b, std::size_t* at) {
  const std::size_t n = Le(b, *at, 4);
  std::string s(reinterpret_cast<const char*>(b.data()) + *at + 4, n);
  *at += 4 + n;
  return s;
}

// Writes a small uncompressed file whose every record the test then checks.
std::vector<std::uint8_t> SmallFile(const std::filesystem::path& path) {
  Status status;
  WriterOptions options;
  options.profile = "lvt";
  options.library = "spec-test";
  options.compression = Compression::kNone;
  std::unique_ptr<Writer> writer = Writer::Open(path, options, &status);
  EXPECT_TRUE(writer) << status.message;
  const std::uint8_t schema_text[] = {'a', 'b'};
  const std::uint16_t schema = writer->AddSchema("S", "ros2msg", schema_text);
  const std::uint16_t channel = writer->AddChannel(schema, "/t", "cdr", {{"k", "v"}});
  const std::uint8_t one[] = {1, 2, 3};
  const std::uint8_t two[] = {4};
  EXPECT_TRUE(writer->WriteMessage(channel, 10, 2000, 1999, one).ok);
  EXPECT_TRUE(writer->WriteMessage(channel, 11, 1000, 999, two).ok);  // earlier log time
  EXPECT_TRUE(writer->WriteMetadata("m", {{"a", "b"}}).ok);
  EXPECT_TRUE(writer->Close().ok);
  return test::ReadBytes(path);
}

// The small file split into its sections by the footer, as a reader following the spec would.
class McapSpecBytes : public testing::Test {
 protected:
  void SetUp() override {
    b = SmallFile(dir / "small.mcap");
    ASSERT_GT(b.size(), 100u);
    footer = b.size() - 8 - 29;  // Footer: the last record, 1 + 8 + 20 bytes (spec "Footer")
    ASSERT_EQ(b[footer], 0x02);
    ASSERT_EQ(Le(b, footer + 1, 8), 20u);
    summary_start = Le(b, footer + 9, 8);
    summary_offset_start = Le(b, footer + 17, 8);
    ASSERT_GT(summary_start, 8u);
    ASSERT_GT(summary_offset_start, summary_start);
    ASSERT_LT(summary_offset_start, footer);
    data = SplitRecords(b, 8, summary_start);
    summary = SplitRecords(b, summary_start, summary_offset_start);
    ASSERT_EQ(data.size(), 7u);
    ASSERT_EQ(summary.size(), 5u);
  }

  TempFolder dir;
  std::vector<std::uint8_t> b;
  std::size_t footer = 0;
  std::size_t summary_start = 0;
  std::size_t summary_offset_start = 0;
  std::vector<TopRecord> data;
  std::vector<TopRecord> summary;
};

TEST_F(McapSpecBytes, MagicAtBothEndsAndFooterCrcOverTheSummary) {
  EXPECT_EQ(std::memcmp(b.data(), kSpecMagic, 8), 0);
  EXPECT_EQ(std::memcmp(b.data() + b.size() - 8, kSpecMagic, 8), 0);
  // Spec: CRC from the summary start through Footer.summary_offset_start.
  const auto summary_crc = static_cast<std::uint32_t>(Le(b, footer + 25, 4));
  EXPECT_EQ(summary_crc,
            BitwiseCrc32(std::span(b).subspan(summary_start, footer + 25 - summary_start)));
}

TEST_F(McapSpecBytes, DataSectionStartsWithHeaderAndEndsWithDataEnd) {
  std::vector<std::uint8_t> opcodes;
  for (const TopRecord& r : data) opcodes.push_back(r.opcode);
  EXPECT_EQ(opcodes, (std::vector<std::uint8_t>{0x01, 0x03, 0x04, 0x0C, 0x06, 0x07, 0x0F}));
  std::size_t at = data[0].content;
  EXPECT_EQ(StringAt(b, &at), "lvt");
  EXPECT_EQ(StringAt(b, &at), "spec-test");
  // Schema: id, name, encoding, uint32-prefixed data.
  at = data[1].content;
  EXPECT_EQ(Le(b, at, 2), 1u);
  at += 2;
  EXPECT_EQ(StringAt(b, &at), "S");
  EXPECT_EQ(StringAt(b, &at), "ros2msg");
  EXPECT_EQ(StringAt(b, &at), "ab");
  // Channel: id, schema id, topic, encoding, Map<string,string> with a byte length.
  at = data[2].content;
  EXPECT_EQ(Le(b, at, 2), 1u);
  EXPECT_EQ(Le(b, at + 2, 2), 1u);
  at += 4;
  EXPECT_EQ(StringAt(b, &at), "/t");
  EXPECT_EQ(StringAt(b, &at), "cdr");
  EXPECT_EQ(Le(b, at, 4), 10u);  // "k" and "v" with their lengths
  at += 4;
  EXPECT_EQ(StringAt(b, &at), "k");
  EXPECT_EQ(StringAt(b, &at), "v");
  EXPECT_EQ(at, data[2].content + data[2].length);
  // DataEnd: CRC of every byte before it.
  const TopRecord& data_end = data[6];
  EXPECT_EQ(data_end.length, 4u);
  EXPECT_EQ(Le(b, data_end.content, 4), BitwiseCrc32(std::span(b).first(data_end.offset)));
}

TEST_F(McapSpecBytes, ChunkHoldsTheMessagesAndItsIndexIsSortedByLogTime) {
  // Chunk: start/end times over both messages, sizes, CRC of the records, "" compression.
  const TopRecord& chunk = data[4];
  std::size_t at = chunk.content;
  EXPECT_EQ(Le(b, at, 8), 1000u);
  EXPECT_EQ(Le(b, at + 8, 8), 2000u);
  const std::size_t uncompressed_size = Le(b, at + 16, 8);
  const auto chunk_crc = static_cast<std::uint32_t>(Le(b, at + 24, 4));
  at += 28;
  EXPECT_EQ(StringAt(b, &at), "");
  ASSERT_EQ(Le(b, at, 8), uncompressed_size);
  const std::size_t records = at + 8;
  EXPECT_EQ(records + uncompressed_size, chunk.content + chunk.length);
  EXPECT_EQ(chunk_crc, BitwiseCrc32(std::span(b).subspan(records, uncompressed_size)));
  const std::vector<TopRecord> inner = SplitRecords(b, records, records + uncompressed_size);
  ASSERT_EQ(inner.size(), 2u);
  for (const TopRecord& m : inner) EXPECT_EQ(m.opcode, 0x05);
  EXPECT_EQ(Le(b, inner[0].content, 2), 1u);       // channel
  EXPECT_EQ(Le(b, inner[0].content + 2, 4), 10u);  // sequence
  EXPECT_EQ(Le(b, inner[0].content + 6, 8), 2000u);
  EXPECT_EQ(Le(b, inner[0].content + 14, 8), 1999u);
  EXPECT_EQ(inner[0].length, 22u + 3);
  EXPECT_EQ(b[inner[0].content + 22], 1);
  // Message Index right after the chunk: entries by log time, offsets into the records.
  const TopRecord& index = data[5];
  EXPECT_EQ(Le(b, index.content, 2), 1u);
  ASSERT_EQ(Le(b, index.content + 2, 4), 32u);
  EXPECT_EQ(Le(b, index.content + 6, 8), 1000u);
  EXPECT_EQ(Le(b, index.content + 14, 8), inner[1].offset - records);
  EXPECT_EQ(Le(b, index.content + 22, 8), 2000u);
  EXPECT_EQ(Le(b, index.content + 30, 8), 0u);
}

TEST_F(McapSpecBytes, SummaryIsGroupedByOpcodeAndSummaryOffsetsDescribeTheGroups) {
  std::map<std::uint8_t, std::pair<std::size_t, std::size_t>> groups;  // start, length
  std::vector<std::uint8_t> opcodes;
  for (const TopRecord& r : summary) {
    auto [it, added] = groups.try_emplace(r.opcode, r.offset, 0);
    EXPECT_TRUE(added || it->second.first + it->second.second == r.offset) << "not grouped";
    it->second.second += 9 + r.length;
    opcodes.push_back(r.opcode);
  }
  EXPECT_EQ(opcodes, (std::vector<std::uint8_t>{0x03, 0x04, 0x0B, 0x08, 0x0D}));
  const std::vector<TopRecord> offsets = SplitRecords(b, summary_offset_start, footer);
  ASSERT_EQ(offsets.size(), groups.size());
  for (const TopRecord& r : offsets) {
    ASSERT_EQ(r.opcode, 0x0E);
    const std::uint8_t group = b[r.content];
    ASSERT_TRUE(groups.contains(group));
    EXPECT_EQ(Le(b, r.content + 1, 8), groups[group].first);
    EXPECT_EQ(Le(b, r.content + 9, 8), groups[group].second);
  }
}

TEST_F(McapSpecBytes, StatisticsAndIndexesPointAtTheirRecords) {
  const TopRecord& stats = summary[2];
  EXPECT_EQ(Le(b, stats.content, 8), 2u);       // messages
  EXPECT_EQ(Le(b, stats.content + 8, 2), 1u);   // schemas
  EXPECT_EQ(Le(b, stats.content + 10, 4), 1u);  // channels
  EXPECT_EQ(Le(b, stats.content + 14, 4), 0u);  // attachments
  EXPECT_EQ(Le(b, stats.content + 18, 4), 1u);  // metadata
  EXPECT_EQ(Le(b, stats.content + 22, 4), 1u);  // chunks
  EXPECT_EQ(Le(b, stats.content + 26, 8), 1000u);
  EXPECT_EQ(Le(b, stats.content + 34, 8), 2000u);
  EXPECT_EQ(Le(b, stats.content + 42, 4), 10u);  // one uint16 -> uint64 entry
  EXPECT_EQ(Le(b, stats.content + 46, 2), 1u);
  EXPECT_EQ(Le(b, stats.content + 48, 8), 2u);
  // Chunk Index: where the chunk and its message index are, compression and sizes.
  const TopRecord& chunk = data[4];
  const TopRecord& index = data[5];
  const std::size_t uncompressed_size = Le(b, chunk.content + 16, 8);
  std::size_t at = summary[3].content;
  EXPECT_EQ(Le(b, at + 16, 8), chunk.offset);
  EXPECT_EQ(Le(b, at + 24, 8), 9 + chunk.length);
  EXPECT_EQ(Le(b, at + 32, 4), 10u);
  EXPECT_EQ(Le(b, at + 36, 2), 1u);
  EXPECT_EQ(Le(b, at + 38, 8), index.offset);
  EXPECT_EQ(Le(b, at + 46, 8), 9 + index.length);
  at += 54;
  EXPECT_EQ(StringAt(b, &at), "");
  EXPECT_EQ(Le(b, at, 8), uncompressed_size);
  EXPECT_EQ(Le(b, at + 8, 8), uncompressed_size);
  // Metadata Index points at the Metadata record.
  EXPECT_EQ(Le(b, summary[4].content, 8), data[3].offset);
  EXPECT_EQ(Le(b, summary[4].content + 8, 8), 9 + data[3].length);
}

// ---- Files built by hand from the spec ----

class Builder {
 public:
  Builder() { bytes_.assign(kSpecMagic, kSpecMagic + 8); }
  Builder& U8(std::uint8_t v) { return Put(v, 1); }
  Builder& U16(std::uint64_t v) { return Put(v, 2); }
  Builder& U32(std::uint64_t v) { return Put(v, 4); }
  Builder& U64(std::uint64_t v) { return Put(v, 8); }
  Builder& Str(const std::string& s) {
    U32(s.size());
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    return *this;
  }
  Builder& Begin(std::uint8_t opcode) {
    U8(opcode);
    starts_.push_back(bytes_.size());
    return U64(0);
  }
  Builder& End() {
    const std::size_t at = starts_.back();
    starts_.pop_back();
    const std::uint64_t length = bytes_.size() - at - 8;
    for (int i = 0; i < 8; ++i)
      bytes_[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (8 * i));
    return *this;
  }
  Builder& Footer() {
    Begin(0x02).U64(0).U64(0).U32(0).End();
    bytes_.insert(bytes_.end(), kSpecMagic, kSpecMagic + 8);
    return *this;
  }
  std::size_t size() const { return bytes_.size(); }
  std::vector<std::uint8_t> bytes() const { return bytes_; }

 private:
  Builder& Put(std::uint64_t v, int width) {
    for (int i = 0; i < width; ++i) bytes_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    return *this;
  }
  std::vector<std::uint8_t> bytes_;
  std::vector<std::size_t> starts_;
};

void Message(
    Builder& f, std::uint16_t channel, std::uint32_t seq, std::uint64_t t, std::uint8_t byte) {
  f.Begin(0x05).U16(channel).U32(seq).U64(t).U64(t).U8(byte).End();
}

TEST(McapHandBuiltFile, ReadsLooseMessagesAndSkipsUnknownRecords) {
  Builder f;
  f.Begin(0x01).Str("").Str("hand").End();
  f.Begin(0x03).U16(1).Str("S").Str("jsonschema").Str("{}").End();
  f.Begin(0x04).U16(7).U16(1).Str("/loose").Str("json").U32(0).End();
  Message(f, 7, 1, 100, 'a');
  f.Begin(0x80).U32(0xDEADBEEF).End();  // private record
  f.Begin(0x40).End();                  // reserved opcode unknown to this reader
  f.Begin(0x04).U16(8).U16(0).Str("/more").Str("json").U32(0).U8(0xEE).End();  // extra field
  Message(f, 8, 2, 200, 'b');
  Message(f, 7, 3, 300, 'c');
  f.Begin(0x0F).U32(0).End();
  f.Footer();
  Status status;
  std::unique_ptr<Reader> reader = Reader::FromBytes(f.bytes(), &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_FALSE(reader->recovered()) << reader->problems().front().what;
  EXPECT_FALSE(reader->indexed());
  EXPECT_EQ(reader->header().library, "hand");
  EXPECT_EQ(reader->channels().size(), 2u);
  const std::vector<test::TestMessage> got = test::ReadAll(*reader);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].topic, "/loose");
  EXPECT_EQ(got[1].topic, "/more");
  EXPECT_EQ(got[2].sequence, 3u);
  EXPECT_EQ(got[2].data, std::vector<std::uint8_t>{'c'});
}

TEST(McapHandBuiltFile, DefinitionsInsideAChunkAreAnnouncedBeforeTheirMessages) {
  Builder inner;  // records of the chunk, built with the same helper then cut out
  inner.Begin(0x03).U16(2).Str("S2").Str("x").Str("").End();
  inner.Begin(0x04).U16(3).U16(2).Str("/inside").Str("cdr").U32(0).End();
  Message(inner, 3, 9, 50, 'z');
  std::vector<std::uint8_t> records = inner.bytes();
  records.erase(records.begin(), records.begin() + 8);  // drop the magic

  Builder f;
  f.Begin(0x01).Str("").Str("").End();
  f.Begin(0x06).U64(50).U64(50).U64(records.size()).U32(BitwiseCrc32(records)).Str("");
  f.U64(records.size());
  for (std::uint8_t byte : records) f.U8(byte);
  f.End();
  f.Begin(0x0F).U32(0).End();
  f.Footer();
  Status status;
  std::unique_ptr<Reader> reader = Reader::FromBytes(f.bytes(), &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_FALSE(reader->recovered());
  std::vector<std::string> events;
  RecordVisitor visitor;
  visitor.on_schema = [&](const Schema& s) { events.push_back("schema " + s.name); };
  visitor.on_channel = [&](const Channel& c) { events.push_back("channel " + c.topic); };
  visitor.on_message = [&](const Channel& c, const MessageView& m) {
    events.push_back("message " + c.topic + " " + std::to_string(m.sequence));
    return true;
  };
  ASSERT_TRUE(reader->ForEachRecord(visitor).ok);
  EXPECT_EQ(events,
            (std::vector<std::string>{"schema S2", "channel /inside", "message /inside 9"}));
}

}  // namespace
}  // namespace lvt::mcap
