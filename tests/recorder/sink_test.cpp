// The recorder's disk side without DDS: what is pushed comes back from the file byte for byte,
// in order, with its times; rotation splits a session into numbered files that each open on
// their own; a full queue drops and counts instead of growing; each file's totals metadata
// says what it holds and what the session lost.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "recorder_options.h"
#include "recording/conventions.h"
#include "recording/idl_texts.h"
#include "recording/recording_file.h"
#include "recording_sink.h"
#include "dds/topics.h"
#include "sequence_gaps.h"

namespace lvt::recorder {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("lvt-recorder-sink-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<RecordedChannel> TwoChannels() {
  return {{"CameraFrame",
           "lvt::CameraFrame",
           std::string(recording::SelfContainedIdlFor("lvt::CameraFrame")),
           "sensor-stream"},
          {"Markers3D",
           "lvt::Markers3D",
           std::string(recording::SelfContainedIdlFor("lvt::Markers3D")),
           "sensor-stream"}};
}

struct Pushed {
  std::size_t channel;
  std::int64_t log_ns, publish_ns;
  std::vector<std::uint8_t> bytes;
};

std::vector<Pushed> MakeMessages(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Pushed> out;
  for (int i = 0; i < n; ++i) {
    std::vector<std::uint8_t> bytes(4 + rng() % 2000);
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    out.push_back({static_cast<std::size_t>(rng() % 2),
                   1'000'000'000LL + i * 1000LL,
                   999'000'000LL + i * 1000LL,
                   std::move(bytes)});
  }
  return out;
}

// Every message of every file, per channel, in file order.
std::map<std::string, std::vector<std::vector<std::uint8_t>>> ReadAll(
    const std::vector<fs::path>& files) {
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> got;
  for (const fs::path& f : files) {
    std::string error;
    const auto file = recording::RecordingFile::Open(f, &error);
    EXPECT_NE(file, nullptr) << error;
    if (file == nullptr) continue;
    EXPECT_TRUE(file->container().indexed()) << f;
    EXPECT_FALSE(file->container().recovered()) << f;
    const mcap::Status s =
        file->ForEach({}, [&](const recording::RecordedTopic& t, const mcap::MessageView& m) {
          got[t.topic].emplace_back(m.data.begin(), m.data.end());
          return true;
        });
    EXPECT_TRUE(s.ok) << s.message;
  }
  return got;
}

TEST(RecordingSink, WhatIsPushedComesBackInOrderWithItsTimes) {
  const fs::path dir = Scratch("roundtrip");
  RecorderOptions options;
  options.output = dir / "r.mcap";
  options.chunk_size_bytes = 16 << 10;  // several chunks
  const auto messages = MakeMessages(3000, 1);
  {
    RecordingSink sink(options, TwoChannels(), {{"lab", "test"}}, "[lab]\nname = \"t\"\n");
    ASSERT_EQ(sink.Start(), "");
    for (const Pushed& m : messages) sink.Push(m.channel, m.log_ns, m.publish_ns, m.bytes);
    ASSERT_EQ(sink.Finish({0, 5}), "");
    const SinkProgress p = sink.Progress();
    EXPECT_EQ(p.files.size(), 1u);
    EXPECT_EQ(p.channels[0].messages + p.channels[1].messages, messages.size());
    EXPECT_EQ(p.channels[0].dropped + p.channels[1].dropped, 0u);
  }
  std::string error;
  const auto file = recording::RecordingFile::Open(options.output, &error);
  ASSERT_NE(file, nullptr) << error;
  EXPECT_EQ(file->container().header().profile, recording::kProfile);
  EXPECT_GT(file->container().chunk_indexes().size(), 3u);
  EXPECT_EQ(file->LabConfigText(), "[lab]\nname = \"t\"\n");
  ASSERT_EQ(file->topics().size(), 2u);
  for (const auto& t : file->topics()) EXPECT_TRUE(t.usable()) << t.unusable_because;
  std::size_t next[2] = {0, 0};
  std::vector<std::vector<const Pushed*>> per_channel(2);
  for (const Pushed& m : messages) per_channel[m.channel].push_back(&m);
  const mcap::Status s =
      file->ForEach({}, [&](const recording::RecordedTopic& t, const mcap::MessageView& m) {
        const std::size_t c = t.topic == "CameraFrame" ? 0 : 1;
        EXPECT_LT(next[c], per_channel[c].size());
        if (next[c] >= per_channel[c].size()) return false;
        const Pushed& want = *per_channel[c][next[c]];
        EXPECT_EQ(m.sequence, next[c]) << "sequence counts per channel from 0";
        EXPECT_EQ(m.log_time_ns, static_cast<std::uint64_t>(want.log_ns));
        EXPECT_EQ(m.publish_time_ns, static_cast<std::uint64_t>(want.publish_ns));
        EXPECT_TRUE(std::equal(m.data.begin(), m.data.end(), want.bytes.begin(), want.bytes.end()));
        ++next[c];
        return true;
      });
  EXPECT_TRUE(s.ok) << s.message;
  EXPECT_EQ(next[0], per_channel[0].size());
  EXPECT_EQ(next[1], per_channel[1].size());
  const mcap::StringMap* totals = file->FindMetadata(recording::kTotalsMetadata);
  ASSERT_NE(totals, nullptr);
  EXPECT_EQ(totals->at("complete"), "true");
  EXPECT_EQ(totals->at("CameraFrame.messages"), std::to_string(per_channel[0].size()));
  EXPECT_EQ(totals->at("CameraFrame.lost"), "0");
  EXPECT_EQ(totals->at("Markers3D.lost"), "5") << "the DDS side's losses are recorded";
  const mcap::StringMap* session = file->FindMetadata(recording::kSessionMetadata);
  ASSERT_NE(session, nullptr);
  EXPECT_EQ(session->at("lab"), "test");
  EXPECT_EQ(session->at("file_index"), "1");
}

TEST(RecordingSink, RotationBySizeGivesNumberedFilesThatEachOpen) {
  const fs::path dir = Scratch("rotation");
  RecorderOptions options;
  options.output = dir / "session.mcap";
  options.chunk_size_bytes = 8 << 10;
  options.rotate_bytes = 200 << 10;
  options.flush_interval = std::chrono::milliseconds(10);
  const auto messages = MakeMessages(2000, 2);  // ~2 MB: about ten files
  RecordingSink sink(options, TwoChannels(), {}, "");
  ASSERT_EQ(sink.Start(), "");
  // Pushed in slices the writer thread takes one at a time, so it checks the size between them.
  for (std::size_t i = 0; i < messages.size(); ++i) {
    sink.Push(messages[i].channel, messages[i].log_ns, messages[i].publish_ns, messages[i].bytes);
    if (i % 50 == 49) {
      while (sink.Progress().queued_bytes > 0) std::this_thread::yield();
    }
  }
  ASSERT_EQ(sink.Finish({0, 0}), "");
  const SinkProgress p = sink.Progress();
  ASSERT_GE(p.files.size(), 5u);
  EXPECT_EQ(p.files.front(), dir / "session-001.mcap");
  EXPECT_EQ(p.files[1], dir / "session-002.mcap");
  for (const auto& f : p.files) EXPECT_TRUE(fs::exists(f)) << f;
  const auto got = ReadAll(p.files);
  std::size_t total = 0;
  for (const auto& [topic, list] : got) total += list.size();
  EXPECT_EQ(total, messages.size()) << "every message in exactly one file";
}

TEST(RecordingSink, AFullQueueDropsAndCountsInsteadOfGrowing) {
  const fs::path dir = Scratch("full");
  RecorderOptions options;
  options.output = dir / "r.mcap";
  options.max_queue_bytes = 4096;
  RecordingSink sink(options, TwoChannels(), {}, "");
  ASSERT_EQ(sink.Start(), "");
  // 100 pushes of 3 KB in a burst: the queue holds one at a time at most, whatever the thread
  // manages to take meanwhile; pushes that do not fit are dropped and counted.
  for (int i = 0; i < 100; ++i) sink.Push(0, i, i, std::vector<std::uint8_t>(3000, 7));
  ASSERT_EQ(sink.Finish({0, 0}), "");
  const SinkProgress p = sink.Progress();
  EXPECT_EQ(p.channels[0].messages + p.channels[0].dropped, 100u);
  const auto got = ReadAll(p.files);
  const std::size_t written = got.count("CameraFrame") ? got.at("CameraFrame").size() : 0;
  EXPECT_EQ(written, p.channels[0].messages);
  std::string error;
  const auto file = recording::RecordingFile::Open(p.files.front(), &error);
  ASSERT_NE(file, nullptr);
  EXPECT_EQ(file->FindMetadata(recording::kTotalsMetadata)->at("CameraFrame.lost"),
            std::to_string(p.channels[0].dropped));
}

TEST(RecordingSink, AnUnwritableFolderIsReportedNamingIt) {
  RecorderOptions options;
  options.output = "/proc/lvt-no-such-place/r.mcap";
  RecordingSink sink(options, TwoChannels(), {}, "");
  const std::string error = sink.Start();
  EXPECT_NE(error.find("/proc/lvt-no-such-place"), std::string::npos) << error;
}

// The counter check finds its fields from the IDL layout and counts only jumps: per key, a
// restart (counter back to 0) is no gap.
TEST(SequenceGaps, CountsJumpsPerKeyAndNotRestarts) {
  auto gaps = SequenceGaps::For(&lvt_EncoderSample::unit_id, &lvt_EncoderSample::seq);
  ASSERT_TRUE(gaps.has_value());
  const auto observe = [&](int unit, std::uint64_t seq) {
    lvt_EncoderSample e{};
    e.unit_id = unit;
    e.seq = seq;
    e.count = -1;  // bytes that must not be mistaken for the counter
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(dds::EncodeCdr(e, bytes).ok());
    gaps->Observe(bytes);
  };
  for (std::uint64_t s : {0, 1, 2, 5, 6}) observe(1, s);  // 3 and 4 missing
  for (std::uint64_t s : {10, 11, 12}) observe(2, s);     // another key, its own counter
  for (std::uint64_t s : {0, 1, 3}) observe(1, s);        // restarted writer, then 2 missing
  EXPECT_EQ(gaps->gaps(), 3u);
  auto keyless = SequenceGaps::ForKeyless(&lvt_Markers3D::seq);
  ASSERT_TRUE(keyless.has_value());
}

}  // namespace
}  // namespace lvt::recorder
