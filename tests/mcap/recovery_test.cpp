// Damaged files: cut off at every offset, flipped bytes, foreign and empty files, repair, and
// a writer killed with SIGKILL.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "../fuzz/fuzz_inputs.h"
#include "mcap/repair.h"
#include "mcap_test_util.h"

namespace lvt::mcap {
namespace {

using test::Le;
using test::ReadAll;
using test::TempFolder;
using test::TestMessage;

// Where each chunk of a file ends and how many messages it holds, found with the test's own
// parser: top-level records after the Header, and for each Chunk the entries of the Message
// Index records that follow it.
struct ChunkSpan {
  std::size_t offset = 0;
  std::size_t end = 0;
  std::size_t messages = 0;
};

std::vector<ChunkSpan> ChunkLayout(std::span<const std::uint8_t> b) {
  std::vector<ChunkSpan> chunks;
  std::size_t at = 8;
  while (at + 9 <= b.size()) {
    const std::uint8_t opcode = b[at];
    const std::size_t length = Le(b, at + 1, 8);
    if (opcode == 0x0F) break;  // DataEnd
    if (opcode == 0x06) chunks.push_back(ChunkSpan{at, at + 9 + length, 0});
    if (opcode == 0x07) chunks.back().messages += Le(b, at + 9 + 2, 4) / 16;
    at += 9 + length;
  }
  return chunks;
}

std::size_t MessagesBefore(const std::vector<ChunkSpan>& chunks, std::size_t cut) {
  std::size_t n = 0;
  for (const ChunkSpan& c : chunks) {
    if (c.end <= cut) n += c.messages;
  }
  return n;
}

std::vector<TestMessage> Prefix(const std::vector<TestMessage>& all, std::size_t n) {
  return {all.begin(), all.begin() + static_cast<std::ptrdiff_t>(n)};
}

void SweepCuts(Compression compression, std::size_t stride) {
  TempFolder dir;
  const auto path = dir / "sweep.mcap";
  WriterOptions options;
  options.compression = compression;
  options.chunk_size_bytes = 600;
  const test::SampleFile sample = test::WriteSample(path, options, 80);
  const std::vector<std::uint8_t> bytes = test::ReadBytes(path);
  const std::vector<ChunkSpan> chunks = ChunkLayout(bytes);
  ASSERT_GT(chunks.size(), 5u);
  std::size_t total = 0;
  for (const ChunkSpan& c : chunks) total += c.messages;
  ASSERT_EQ(total, sample.messages.size());
  // End of the last Channel record: from there on all three channels must be known.
  std::size_t definitions_end = 0;
  for (std::size_t at = 8; bytes[at] != 0x06; at += 9 + Le(bytes, at + 1, 8)) {
    if (bytes[at] == 0x04) definitions_end = at + 9 + Le(bytes, at + 1, 8);
  }
  for (std::size_t cut = 0; cut <= bytes.size(); cut += (cut < 64 ? 1 : stride)) {
    Status status;
    std::unique_ptr<Reader> reader =
        Reader::FromBytes(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + cut), &status);
    if (cut < 8) {
      EXPECT_FALSE(reader) << cut;
      continue;
    }
    ASSERT_TRUE(reader) << "cut at " << cut << ": " << status.message;
    EXPECT_EQ(reader->recovered(), cut < bytes.size()) << cut;
    if (cut >= definitions_end) {
      EXPECT_EQ(reader->channels().size(), 3u) << cut;
    } else {
      EXPECT_LT(reader->channels().size(), 3u) << cut;
    }
    const std::vector<TestMessage> got = ReadAll(*reader);
    const std::size_t expected = MessagesBefore(chunks, cut);
    ASSERT_EQ(got.size(), expected) << "cut at " << cut << " of " << bytes.size();
    ASSERT_EQ(got, Prefix(sample.messages, expected)) << "cut at " << cut;
  }
}

TEST(McapRecovery, CutAtEveryOffsetKeepsExactlyTheCompleteChunks) {
  SweepCuts(Compression::kNone, 1);
}

TEST(McapRecovery, CutCompressedFilesKeepExactlyTheCompleteChunks) {
  SweepCuts(Compression::kZstd, 3);
  SweepCuts(Compression::kLz4, 5);
}

void FlipLastChunk(Compression compression) {
  TempFolder dir;
  const auto path = dir / "flipped.mcap";
  WriterOptions options;
  options.compression = compression;
  options.chunk_size_bytes = 2000;
  const test::SampleFile sample = test::WriteSample(path, options, 200);
  std::vector<std::uint8_t> bytes = test::ReadBytes(path);
  const std::vector<ChunkSpan> chunks = ChunkLayout(bytes);
  ASSERT_GT(chunks.size(), 3u);
  const ChunkSpan& last = chunks.back();
  bytes[last.end - 20] ^= 0x5A;  // inside the records, past the chunk's fixed fields
  Status status;
  std::unique_ptr<Reader> reader = Reader::FromBytes(bytes, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_TRUE(reader->indexed()) << "the summary is intact";
  IterationReport report;
  const std::vector<TestMessage> got = ReadAll(*reader, &status, &report);
  EXPECT_FALSE(status.ok);
  EXPECT_EQ(report.chunks_skipped, 1u);
  EXPECT_EQ(report.chunks_read, chunks.size() - 1);
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_EQ(report.problems[0].offset, last.offset);
  if (compression == Compression::kNone) {
    EXPECT_NE(report.problems[0].what.find("CRC mismatch"), std::string::npos)
        << report.problems[0].what;
  }
  EXPECT_EQ(got, Prefix(sample.messages, sample.messages.size() - last.messages));
}

TEST(McapRecovery, FlippedByteInLastChunkLosesOnlyThatChunk) {
  FlipLastChunk(Compression::kNone);
  FlipLastChunk(Compression::kZstd);
  FlipLastChunk(Compression::kLz4);
}

TEST(McapRecovery, DamagedChunkOfACutFileIsSkippedAndLaterChunksStillRead) {
  TempFolder dir;
  const auto path = dir / "cut_and_flipped.mcap";
  WriterOptions options;
  options.compression = Compression::kNone;
  options.chunk_size_bytes = 1000;
  const test::SampleFile sample = test::WriteSample(path, options, 200);
  std::vector<std::uint8_t> bytes = test::ReadBytes(path);
  const std::vector<ChunkSpan> chunks = ChunkLayout(bytes);
  ASSERT_GT(chunks.size(), 5u);
  bytes.resize(chunks[4].end);  // no summary: scanned
  bytes[chunks[1].end - 10] ^= 0xFF;
  Status status;
  std::unique_ptr<Reader> reader = Reader::FromBytes(bytes, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_FALSE(reader->indexed());
  IterationReport report;
  const std::vector<TestMessage> got = ReadAll(*reader, &status, &report);
  EXPECT_EQ(report.chunks_skipped, 1u);
  std::vector<TestMessage> expected =
      Prefix(sample.messages, MessagesBefore(chunks, chunks[4].end));
  expected.erase(
      expected.begin() + static_cast<std::ptrdiff_t>(chunks[0].messages),
      expected.begin() + static_cast<std::ptrdiff_t>(chunks[0].messages + chunks[1].messages));
  EXPECT_EQ(got, expected);
}

TEST(McapRecovery, CorruptSummaryFallsBackToTheDataSection) {
  TempFolder dir;
  const auto path = dir / "summary.mcap";
  const test::SampleFile sample = test::WriteSample(path, WriterOptions{}, 300);
  std::vector<std::uint8_t> bytes = test::ReadBytes(path);
  const std::size_t footer = bytes.size() - 8 - 29;
  const std::size_t summary_start = Le(bytes, footer + 9, 8);
  bytes[summary_start + 12] ^= 0x01;
  Status status;
  std::unique_ptr<Reader> reader = Reader::FromBytes(bytes, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_TRUE(reader->recovered());
  EXPECT_FALSE(reader->indexed());
  ASSERT_FALSE(reader->problems().empty());
  EXPECT_NE(reader->problems()[0].what.find("summary CRC mismatch"), std::string::npos);
  EXPECT_EQ(reader->problems()[0].offset, summary_start);
  EXPECT_EQ(reader->channels().size(), 3u);
  EXPECT_EQ(ReadAll(*reader), sample.messages);
}

TEST(McapRecovery, ForeignEmptyAndMissingFilesAreClearErrors) {
  TempFolder dir;
  Status status;
  const auto text = dir / "notes.txt";
  const std::string words = "this is not a recording\n";
  test::WriteBytes(text,
                   std::span(reinterpret_cast<const std::uint8_t*>(words.data()), words.size()));
  EXPECT_FALSE(Reader::Open(text, &status));
  EXPECT_NE(status.message.find("not an MCAP file (no magic)"), std::string::npos)
      << status.message;
  EXPECT_NE(status.message.find(text.string()), std::string::npos);

  const auto empty = dir / "empty.mcap";
  test::WriteBytes(empty, {});
  EXPECT_FALSE(Reader::Open(empty, &status));
  EXPECT_NE(status.message.find("not an MCAP file (no magic)"), std::string::npos)
      << status.message;
  EXPECT_NE(status.message.find("empty"), std::string::npos);

  EXPECT_FALSE(Reader::Open(dir / "missing.mcap", &status));
  EXPECT_NE(status.message.find("cannot open"), std::string::npos) << status.message;

  EXPECT_FALSE(Reader::FromBytes({0x89, 'M', 'C', 'A'}, &status));
  EXPECT_NE(status.message.find("no magic"), std::string::npos);
  // Magic followed by something else than a Header.
  EXPECT_FALSE(Reader::FromBytes(
      {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n', 0x05, 0, 0, 0, 0, 0, 0, 0, 0}, &status));
  EXPECT_NE(status.message.find("not an MCAP file"), std::string::npos);
}

TEST(McapRepair, CutFileBecomesACompleteFileWithTheRecoveredMessages) {
  TempFolder dir;
  const auto path = dir / "original.mcap";
  WriterOptions options;
  options.chunk_size_bytes = 4096;
  options.profile = "lvt";
  const test::SampleFile sample = test::WriteSample(path, options, 2000);
  std::vector<std::uint8_t> bytes = test::ReadBytes(path);
  const std::vector<ChunkSpan> chunks = ChunkLayout(bytes);
  ASSERT_GT(chunks.size(), 8u);
  const std::size_t cut = (chunks[6].offset + chunks[6].end) / 2;
  bytes.resize(cut);
  const auto cut_path = dir / "cut.mcap";
  test::WriteBytes(cut_path, bytes);
  const auto repaired = dir / "repaired.mcap";
  RepairReport report;
  const Status status = Repair(cut_path, repaired, &report);
  ASSERT_TRUE(status.ok) << status.message;
  EXPECT_TRUE(report.input_recovered);
  EXPECT_FALSE(report.problems.empty());
  const std::size_t expected = MessagesBefore(chunks, cut);
  EXPECT_EQ(report.messages, expected);
  EXPECT_EQ(report.schemas, 2u);
  EXPECT_EQ(report.channels, 3u);

  Status open_status;
  std::unique_ptr<Reader> reader = Reader::Open(repaired, &open_status);
  ASSERT_TRUE(reader) << open_status.message;
  EXPECT_FALSE(reader->recovered());
  EXPECT_TRUE(reader->indexed());
  EXPECT_EQ(reader->header().profile, "lvt");
  ASSERT_TRUE(reader->statistics().has_value());
  EXPECT_EQ(reader->statistics()->message_count, expected);
  EXPECT_EQ(reader->channels().size(), 3u);
  EXPECT_EQ(reader->schemas().at(1).data.size(), 7u);
  EXPECT_EQ(ReadAll(*reader), Prefix(sample.messages, expected));

  // Repairing an intact file keeps everything; replacing the input is refused.
  const auto again = dir / "again.mcap";
  ASSERT_TRUE(Repair(path, again, &report).ok);
  EXPECT_FALSE(report.input_recovered);
  EXPECT_EQ(report.messages, sample.messages.size());
  const Status same = Repair(cut_path, cut_path, &report);
  EXPECT_FALSE(same.ok);
  EXPECT_EQ(test::ReadBytes(cut_path), bytes);
  const auto text = dir / "text.mcap";
  test::WriteBytes(text, std::vector<std::uint8_t>{'h', 'i'});
  EXPECT_FALSE(Repair(text, dir / "x.mcap", &report).ok);
}

// ---- SIGKILL ----

std::vector<std::uint8_t> KillPayload(std::uint32_t sequence) {
  std::vector<std::uint8_t> data(64);
  for (std::size_t j = 0; j < data.size(); ++j)
    data[j] = static_cast<std::uint8_t>(sequence * 31 + j);
  return data;
}

// The child writes without end, flushing every 200 messages and telling the parent, through
// the pipe, how many messages the flushed chunks hold. The small pipe keeps it from running
// far ahead of the parent.
[[noreturn]] void KilledWriter(const std::filesystem::path& path, int report_fd) {
  Status status;
  WriterOptions options;
  options.chunk_size_bytes = 1 << 20;  // only Flush closes chunks
  std::unique_ptr<Writer> writer = Writer::Open(path, options, &status);
  if (!writer) _exit(2);
  const std::uint16_t channel = writer->AddChannel(0, "/kill", "raw");
  for (std::uint32_t seq = 0; seq < 2'000'000; ++seq) {
    if (!writer->WriteMessage(channel, seq, 1000 + seq, 1000 + seq, KillPayload(seq)).ok) _exit(3);
    if ((seq + 1) % 200 == 0) {
      if (!writer->Flush().ok) _exit(4);
      const std::uint64_t flushed = seq + 1;
      if (::write(report_fd, &flushed, sizeof flushed) != sizeof flushed) _exit(5);
    }
  }
  _exit(0);
}

TEST(McapRecovery, SigkilledWriterKeepsEveryFlushedChunk) {
  TempFolder dir;
  const auto path = dir / "killed.mcap";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  (void)::fcntl(fds[1], F_SETPIPE_SZ, 4096);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(fds[0]);
    KilledWriter(path, fds[1]);
  }
  ::close(fds[1]);
  std::uint64_t flushed = 0;
  int reports = 0;
  while (reports < 12) {
    pollfd p{fds[0], POLLIN, 0};
    if (::poll(&p, 1, 30'000) != 1) break;  // bounded: a stuck child fails the test
    if (::read(fds[0], &flushed, sizeof flushed) != sizeof flushed) break;
    ++reports;
  }
  ::kill(pid, SIGKILL);
  int wait_status = 0;
  ASSERT_EQ(::waitpid(pid, &wait_status, 0), pid);
  ::close(fds[0]);
  ASSERT_EQ(reports, 12) << "the child stopped reporting";
  ASSERT_TRUE(WIFSIGNALED(wait_status) && WTERMSIG(wait_status) == SIGKILL);

  Status status;
  std::unique_ptr<Reader> reader = Reader::Open(path, &status);
  ASSERT_TRUE(reader) << status.message;
  EXPECT_TRUE(reader->recovered());
  std::uint32_t next = 0;
  const Status read = reader->ForEachMessage([&](const Channel& channel, const MessageView& m) {
    EXPECT_EQ(channel.topic, "/kill");
    EXPECT_EQ(m.sequence, next);
    EXPECT_EQ(m.log_time_ns, 1000u + m.sequence);
    EXPECT_TRUE(std::ranges::equal(m.data, KillPayload(m.sequence)));
    ++next;
    return true;
  });
  EXPECT_TRUE(read.ok) << read.message;
  EXPECT_GE(next, flushed) << "every message of a reported chunk is in the file";
  EXPECT_EQ(next % 200, 0u) << "whole chunks only";
}

// ---- Robustness: mutated files never crash the reader ----

void ReadEverything(std::vector<std::uint8_t> bytes) {
  Status status;
  ReaderOptions options;
  options.max_chunk_uncompressed_bytes = 16u << 20;
  std::unique_ptr<Reader> reader = Reader::FromBytes(std::move(bytes), &status, options);
  if (!reader) return;
  std::uint64_t sum = 0;
  (void)reader->ForEachMessage([&](const Channel& c, const MessageView& m) {
    sum += c.topic.size() + m.data.size();
    return true;
  });
  // As the fuzz target: the pass that also announces schemas and channels found in chunks.
  RecordVisitor visitor;
  visitor.on_schema = [&](const Schema& s) { sum += s.data.size(); };
  visitor.on_channel = [&](const Channel& c) { sum += c.metadata.size(); };
  visitor.on_message = [&](const Channel&, const MessageView& m) {
    for (const std::uint8_t b : m.data) sum += b;
    return true;
  };
  (void)reader->ForEachRecord(visitor);
  EXPECT_GE(sum, 0u);
}

TEST(McapRecovery, RandomlyMutatedFilesNeverCrashTheReader) {
  TempFolder dir;
  const auto path = dir / "mutate.mcap";
  WriterOptions options;
  options.chunk_size_bytes = 700;
  for (Compression c : {Compression::kNone, Compression::kZstd, Compression::kLz4}) {
    options.compression = c;
    (void)test::WriteSample(path, options, 60);
    const std::vector<std::uint8_t> original = test::ReadBytes(path);
    std::mt19937 rng(static_cast<unsigned>(c) + 11);
    for (int round = 0; round < 1500; ++round) {
      std::vector<std::uint8_t> bytes = original;
      const int flips = 1 + static_cast<int>(rng() % 6);
      for (int i = 0; i < flips; ++i) {
        const std::size_t at = rng() % bytes.size();
        bytes[at] = rng() % 3 == 0 ? 0xFF : static_cast<std::uint8_t>(rng());
      }
      if (rng() % 4 == 0) bytes.resize(rng() % bytes.size());
      ReadEverything(std::move(bytes));
    }
  }
}

// The fuzzer's seeds (tests/fuzz/corpus/mcap_reader/) and the inputs it once crashed or hung
// on (tests/fuzz/regressions/mcap_reader/), kept after the fix.
TEST(McapRecovery, FuzzInputsAreReadWithoutCrashing) {
  const auto files = lvt::test::KeptFuzzInputs("mcap_reader");
  ASSERT_FALSE(files.empty()) << "no inputs in tests/fuzz/corpus|regressions/mcap_reader";
  for (const auto& path : files) ReadEverything(test::ReadBytes(path));
}

}  // namespace
}  // namespace lvt::mcap
