// Writer and reader against each other: round trips for every compression, statistics,
// metadata, flushing, limits and I/O errors.
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "mcap/compression.h"
#include "mcap/crc32.h"
#include "mcap_test_util.h"

namespace lvt::mcap {
namespace {

using test::ReadAll;
using test::TempFolder;
using test::TestMessage;

TEST(McapCrc32, MatchesTheCheckValueAndABitwiseCrc) {
  const std::string check = "123456789";
  const auto* p = reinterpret_cast<const std::uint8_t*>(check.data());
  EXPECT_EQ(Crc32Of({p, check.size()}), 0xCBF43926u);
  std::vector<std::uint8_t> data(10007);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 131 + 7);
  for (std::size_t n : {0u, 1u, 7u, 8u, 9u, 63u, 10007u}) {
    const std::span<const std::uint8_t> part(data.data(), n);
    EXPECT_EQ(Crc32Of(part), test::BitwiseCrc32(part)) << n;
  }
  Crc32 pieces;
  pieces.Update(std::span(data).first(5));
  pieces.Update(std::span(data).subspan(5, 1000));
  pieces.Update(std::span(data).subspan(1005));
  EXPECT_EQ(pieces.value(), Crc32Of(data));
}

TEST(McapCompression, NamesAreTheSpecsAndParsingRefusesUnknown) {
  EXPECT_EQ(CompressionName(Compression::kNone), "");
  EXPECT_EQ(CompressionName(Compression::kZstd), "zstd");
  EXPECT_EQ(CompressionName(Compression::kLz4), "lz4");
  EXPECT_EQ(ParseCompression("none"), Compression::kNone);
  EXPECT_EQ(ParseCompression("zstd"), Compression::kZstd);
  EXPECT_EQ(ParseCompression("lz4"), Compression::kLz4);
  EXPECT_EQ(ParseCompression("gzip"), std::nullopt);
  EXPECT_EQ(CompressionFromRecordName("bz2"), std::nullopt);
}

TEST(McapCompression, DecompressorRefusesSizesTheInputCannotGive) {
  Compressor compressor(1);
  Decompressor decompressor;
  std::vector<std::uint8_t> in(5000, 42);
  std::vector<std::uint8_t> packed;
  std::vector<std::uint8_t> out;
  for (Compression c : {Compression::kZstd, Compression::kLz4}) {
    ASSERT_EQ(compressor.Compress(c, in, &packed), "");
    EXPECT_EQ(decompressor.Decompress(c, packed, in.size(), &out), "");
    EXPECT_EQ(out, in);
    EXPECT_NE(decompressor.Decompress(c, packed, in.size() - 1, &out), "");
    EXPECT_NE(decompressor.Decompress(c, packed, in.size() + 1, &out), "");
    // A claim far beyond any compression ratio is refused before allocating.
    EXPECT_NE(decompressor.Decompress(c, packed, std::uint64_t{1} << 40, &out), "");
    std::vector<std::uint8_t> cut(packed.begin(), packed.begin() + packed.size() / 2);
    EXPECT_NE(decompressor.Decompress(c, cut, in.size(), &out), "");
  }
}

class McapRoundTrip : public testing::TestWithParam<Compression> {};

TEST_P(McapRoundTrip, EveryMessageStatisticAndRecordComesBack) {
  TempFolder dir;
  const auto path = dir / "round_trip.mcap";
  WriterOptions options;
  options.profile = "lvt";
  options.library = "lvt-test 1.0";
  options.compression = GetParam();
  options.chunk_size_bytes = 8 * 1024;
  Status status;
  std::unique_ptr<Writer> writer = Writer::Open(path, options, &status);
  ASSERT_TRUE(writer) << status.message;
  const std::vector<std::uint8_t> schema_text = {'f', 'l', 'o', 'a', 't'};
  const std::uint16_t schema = writer->AddSchema("lvt/Pose", "ros2msg", schema_text);
  const std::uint16_t a = writer->AddChannel(schema, "/pose", "cdr", {{"unit", "1"}});
  const std::uint16_t b = writer->AddChannel(0, "/log", "json");
  const std::uint16_t c = writer->AddChannel(schema, "/pose2", "cdr");
  ASSERT_EQ(schema, 1);
  ASSERT_EQ(a, 1);
  ASSERT_EQ(b, 2);
  ASSERT_EQ(c, 3);
  ASSERT_TRUE(writer->WriteMetadata("lab", {{"name", "hall 3"}, {"units", "8"}}).ok);
  const std::vector<TestMessage> written = test::MakeMessages(4000, 7);
  const std::map<std::string, std::uint16_t> ids = {{"/a", a}, {"/b", b}, {"/c", c}};
  const std::map<std::string, std::string> topics = {
      {"/a", "/pose"}, {"/b", "/log"}, {"/c", "/pose2"}};
  std::vector<TestMessage> expected;
  std::map<std::uint16_t, std::uint64_t> per_channel;
  std::uint64_t first_ns = UINT64_MAX;
  std::uint64_t last_ns = 0;
  for (TestMessage m : written) {
    const std::uint16_t id = ids.at(m.topic);
    ASSERT_TRUE(writer->WriteMessage(id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data).ok);
    m.topic = topics.at(m.topic);
    expected.push_back(m);
    ++per_channel[id];
    first_ns = std::min(first_ns, m.log_time_ns);
    last_ns = std::max(last_ns, m.log_time_ns);
  }
  ASSERT_TRUE(writer->WriteMetadata("run", {{"operator", "me"}}).ok);
  EXPECT_EQ(writer->message_count(), 4000u);
  EXPECT_EQ(writer->channel_message_count(a), per_channel[a]);
  ASSERT_TRUE(writer->Close().ok);
  EXPECT_TRUE(writer->Close().ok) << "a second Close returns the first one's result";
  const std::uint32_t chunks = writer->chunk_count();
  EXPECT_GT(chunks, 10u);
  EXPECT_EQ(writer->bytes_written(), std::filesystem::file_size(path));

  std::unique_ptr<Reader> reader = Reader::Open(path, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_TRUE(reader->indexed());
  EXPECT_FALSE(reader->recovered()) << reader->problems().front().what;
  EXPECT_EQ(reader->header().profile, "lvt");
  EXPECT_EQ(reader->header().library, "lvt-test 1.0");
  ASSERT_EQ(reader->schemas().size(), 1u);
  EXPECT_EQ(reader->schemas().at(1).name, "lvt/Pose");
  EXPECT_EQ(reader->schemas().at(1).data, schema_text);
  ASSERT_EQ(reader->channels().size(), 3u);
  EXPECT_EQ(reader->channels().at(a).metadata.at("unit"), "1");
  EXPECT_EQ(reader->channels().at(b).schema_id, 0);
  EXPECT_EQ(reader->channels().at(c).topic, "/pose2");
  ASSERT_EQ(reader->metadata().size(), 2u);
  EXPECT_EQ(reader->metadata()[0].name, "lab");
  EXPECT_EQ(reader->metadata()[0].metadata.at("name"), "hall 3");
  EXPECT_EQ(reader->metadata()[1].metadata.at("operator"), "me");

  ASSERT_TRUE(reader->statistics().has_value());
  const Statistics& stats = *reader->statistics();
  EXPECT_EQ(stats.message_count, 4000u);
  EXPECT_EQ(stats.schema_count, 1u);
  EXPECT_EQ(stats.channel_count, 3u);
  EXPECT_EQ(stats.attachment_count, 0u);
  EXPECT_EQ(stats.metadata_count, 2u);
  EXPECT_EQ(stats.chunk_count, chunks);
  EXPECT_EQ(stats.message_start_time_ns, first_ns);
  EXPECT_EQ(stats.message_end_time_ns, last_ns);
  EXPECT_EQ(stats.channel_message_counts, per_channel);

  ASSERT_EQ(reader->chunk_indexes().size(), chunks);
  std::uint64_t uncompressed = 0;
  for (const ChunkIndex& index : reader->chunk_indexes()) {
    EXPECT_EQ(index.compression, CompressionName(GetParam()));
    EXPECT_FALSE(index.message_index_offsets.empty());
    EXPECT_LE(index.message_start_time_ns, index.message_end_time_ns);
    uncompressed += index.uncompressed_size;
  }
  EXPECT_GT(uncompressed, 4000u * 31);

  Status read_status;
  IterationReport report;
  const std::vector<TestMessage> got = ReadAll(*reader, &read_status, &report);
  EXPECT_TRUE(read_status.ok) << read_status.message;
  EXPECT_EQ(report.chunks_read, chunks);
  EXPECT_EQ(report.chunks_skipped, 0u);
  ASSERT_EQ(got.size(), expected.size());
  EXPECT_EQ(got, expected);
}

INSTANTIATE_TEST_SUITE_P(AllCompressions,
                         McapRoundTrip,
                         testing::Values(Compression::kNone, Compression::kZstd, Compression::kLz4),
                         [](const testing::TestParamInfo<Compression>& param_info) {
                           const std::string_view name = CompressionName(param_info.param);
                           return name.empty() ? std::string("none") : std::string(name);
                         });

TEST(McapWriter, EmptyRecordingIsAValidFile) {
  TempFolder dir;
  const auto path = dir / "empty.mcap";
  Status status;
  {
    std::unique_ptr<Writer> writer = Writer::Open(path, {}, &status);
    ASSERT_TRUE(writer) << status.message;
  }  // the destructor closes it
  std::unique_ptr<Reader> reader = Reader::Open(path, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_FALSE(reader->recovered());
  ASSERT_TRUE(reader->statistics().has_value());
  EXPECT_EQ(reader->statistics()->message_count, 0u);
  EXPECT_EQ(reader->statistics()->message_start_time_ns, 0u);
  EXPECT_EQ(reader->statistics()->chunk_count, 0u);
  EXPECT_TRUE(ReadAll(*reader).empty());
}

TEST(McapWriter, FlushPutsMessagesInTheFileBeforeClose) {
  TempFolder dir;
  const auto path = dir / "flushed.mcap";
  Status status;
  WriterOptions options;
  options.chunk_size_bytes = 1 << 20;
  std::unique_ptr<Writer> writer = Writer::Open(path, options, &status);
  ASSERT_TRUE(writer) << status.message;
  const std::uint16_t channel = writer->AddChannel(0, "/quiet", "json");
  const std::uint8_t payload[] = {'{', '}'};
  ASSERT_TRUE(writer->WriteMessage(channel, 1, 100, 100, payload).ok);
  ASSERT_TRUE(writer->WriteMessage(channel, 2, 200, 200, payload).ok);
  EXPECT_GT(writer->buffered_bytes(), 0u);
  EXPECT_EQ(writer->chunk_count(), 0u);
  ASSERT_TRUE(writer->Flush().ok);
  EXPECT_EQ(writer->buffered_bytes(), 0u);
  EXPECT_EQ(writer->chunk_count(), 1u);
  ASSERT_TRUE(writer->Flush().ok) << "flushing nothing is a no-op";
  EXPECT_EQ(writer->chunk_count(), 1u);
  ASSERT_TRUE(writer->WriteMessage(channel, 3, 300, 300, payload).ok);  // stays in memory

  std::unique_ptr<Reader> reader = Reader::Open(path, &status);  // while still open
  ASSERT_TRUE(reader) << status.message;
  EXPECT_TRUE(reader->recovered());
  const std::vector<TestMessage> got = ReadAll(*reader);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].topic, "/quiet");
  EXPECT_EQ(got[1].sequence, 2u);
  ASSERT_TRUE(writer->Close().ok);
}

TEST(McapWriter, MessagesLargerThanTheChunkSizeAndEmptyOnesRoundTrip) {
  TempFolder dir;
  const auto path = dir / "sizes.mcap";
  Status status;
  WriterOptions options;
  options.chunk_size_bytes = 1000;
  std::unique_ptr<Writer> writer = Writer::Open(path, options, &status);
  ASSERT_TRUE(writer) << status.message;
  const std::uint16_t channel = writer->AddChannel(0, "/x", "raw");
  std::vector<std::uint8_t> big(300'000);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<std::uint8_t>(i % 251);
  ASSERT_TRUE(writer->WriteMessage(channel, 0, 5, 5, {}).ok);
  ASSERT_TRUE(writer->WriteMessage(channel, 1, 6, 6, big).ok);
  ASSERT_TRUE(writer->WriteMessage(channel, 2, 7, 7, {}).ok);
  ASSERT_TRUE(writer->Close().ok);
  EXPECT_EQ(writer->chunk_count(), 2u);
  std::unique_ptr<Reader> reader = Reader::Open(path, &status);
  ASSERT_TRUE(reader) << status.message;
  const std::vector<TestMessage> got = ReadAll(*reader);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_TRUE(got[0].data.empty());
  EXPECT_EQ(got[1].data, big);
  EXPECT_TRUE(got[2].data.empty());
}

TEST(McapWriter, RefusesBadIdsWithoutBreakingTheFile) {
  TempFolder dir;
  const auto path = dir / "ids.mcap";
  Status status;
  std::unique_ptr<Writer> writer = Writer::Open(path, {}, &status);
  ASSERT_TRUE(writer) << status.message;
  EXPECT_EQ(writer->AddChannel(9, "/bad", "cdr"), 0);
  EXPECT_NE(writer->status().message.find("unknown schema 9"), std::string::npos);
  EXPECT_NE(writer->status().message.find(path.string()), std::string::npos);
  const std::uint8_t byte[] = {1};
  const Status unknown = writer->WriteMessage(4, 0, 1, 1, byte);
  EXPECT_FALSE(unknown.ok);
  EXPECT_NE(unknown.message.find("unknown channel 4"), std::string::npos);
  const std::uint16_t good = writer->AddChannel(0, "/good", "cdr");
  EXPECT_EQ(good, 1);
  EXPECT_TRUE(writer->status().ok);
  EXPECT_TRUE(writer->WriteMessage(good, 0, 1, 1, byte).ok);
  ASSERT_TRUE(writer->Close().ok);
  EXPECT_FALSE(writer->WriteMessage(good, 0, 1, 1, byte).ok) << "closed";
  std::unique_ptr<Reader> reader = Reader::Open(path, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_EQ(ReadAll(*reader).size(), 1u);
}

TEST(McapWriter, IoErrorsNameThePathAndTheReason) {
  Status status;
  EXPECT_FALSE(Writer::Open("/nonexistent-dir/x.mcap", {}, &status));
  EXPECT_NE(status.message.find("/nonexistent-dir/x.mcap"), std::string::npos);
  EXPECT_NE(status.message.find("No such file"), std::string::npos) << status.message;

  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  status = Status::Ok();
  EXPECT_FALSE(Writer::Open("/dev/full", {}, &status));
  EXPECT_NE(status.message.find("/dev/full"), std::string::npos);
  EXPECT_NE(status.message.find("No space left"), std::string::npos) << status.message;
}

}  // namespace
}  // namespace lvt::mcap
