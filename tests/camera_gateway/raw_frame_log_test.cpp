// io/raw_frame_log: lossless round trip of the writer through the reader, and the reader's
// messages on bad input (file and line named, key named, the reader goes on after a bad
// line, never throws).
#include "io/raw_frame_log.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

namespace lvt::io {
namespace {

RawFrame RandomFrame(std::mt19937& rng, std::uint64_t seq) {
  RawFrame f;
  f.unit_id = 1 + static_cast<int>(rng() % 16);
  f.frame_seq = seq;
  f.t_exposure_start_ns = static_cast<std::int64_t>(rng()) * 1000;
  const int n = static_cast<int>(rng() % 129);
  for (int i = 0; i < n; ++i) {
    RawMarkerSample m;
    m.marker_id = static_cast<std::uint16_t>(i);
    m.u_su = static_cast<std::uint16_t>(rng() % 4096);
    m.v_su = static_cast<std::uint16_t>(rng() % 4096);
    m.intensity = static_cast<std::uint8_t>(rng() % 16);
    m.detected = rng() % 4 != 0;
    m.t_sample_ns = f.t_exposure_start_ns + 50'000 + 100'000 * i;
    f.markers.push_back(m);
  }
  f.t_exposure_end_ns = f.t_exposure_start_ns + 100'000 * n;
  return f;
}

void ExpectEqual(const RawFrame& a, const RawFrame& b) {
  EXPECT_EQ(a.unit_id, b.unit_id);
  EXPECT_EQ(a.frame_seq, b.frame_seq);
  EXPECT_EQ(a.t_exposure_start_ns, b.t_exposure_start_ns);
  EXPECT_EQ(a.t_exposure_end_ns, b.t_exposure_end_ns);
  ASSERT_EQ(a.markers.size(), b.markers.size());
  for (std::size_t i = 0; i < a.markers.size(); ++i) {
    EXPECT_EQ(a.markers[i].marker_id, b.markers[i].marker_id);
    EXPECT_EQ(a.markers[i].u_su, b.markers[i].u_su);
    EXPECT_EQ(a.markers[i].v_su, b.markers[i].v_su);
    EXPECT_EQ(a.markers[i].intensity, b.markers[i].intensity);
    EXPECT_EQ(a.markers[i].detected, b.markers[i].detected);
    EXPECT_EQ(a.markers[i].t_sample_ns, b.markers[i].t_sample_ns);
  }
}

TEST(RawFrameLog, WriterAndReaderRoundTrip) {
  std::mt19937 rng(3);
  std::vector<RawFrame> frames;
  for (std::uint64_t k = 0; k < 200; ++k) frames.push_back(RandomFrame(rng, k));
  // The extremes of every field travel too.
  RawFrame extreme;
  extreme.unit_id = std::numeric_limits<std::int32_t>::max();
  extreme.frame_seq = std::numeric_limits<std::uint64_t>::max();
  extreme.t_exposure_start_ns = std::numeric_limits<std::int64_t>::min();
  extreme.t_exposure_end_ns = std::numeric_limits<std::int64_t>::max();
  extreme.markers.push_back(
      {65535, 65535, 65535, 255, true, std::numeric_limits<std::int64_t>::min()});
  frames.push_back(extreme);

  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) / "roundtrip.jsonl";
  RawFrameLogWriter writer;
  ASSERT_TRUE(writer.Open(path, {kRawFrameLogVersion, "round trip test"}).ok);
  for (const RawFrame& f : frames) ASSERT_TRUE(writer.Append(f).ok);
  EXPECT_EQ(writer.frames_written(), frames.size());

  const RawFrameLogContents contents = ReadRawFrameLog(path);
  ASSERT_TRUE(contents.usable()) << contents.status.ToString();
  EXPECT_EQ(contents.header.source, "round trip test");
  EXPECT_TRUE(contents.bad_lines.empty());
  ASSERT_EQ(contents.frames.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) ExpectEqual(contents.frames[i], frames[i]);
}

const std::string kHeader = R"({"format":"lvt-raw-frame-log","version":1})";
const std::string kGood =
    R"({"unit_id":1,"frame_seq":5,"t_exposure_start_ns":100,"t_exposure_end_ns":300,"markers":[)"
    R"({"marker_id":1,"u_su":2000,"v_su":2100,"intensity":9,"detected":true,"t_sample_ns":150}]})";

std::string ErrorOf(const std::string& line) {
  const RawFrameLogContents c =
      ParseRawFrameLog(kHeader + "\n" + line + "\n" + kGood + "\n", "log.jsonl");
  EXPECT_TRUE(c.usable());
  EXPECT_EQ(c.frames.size(), 1u) << "the good line after the bad one must still be read";
  if (c.bad_lines.size() != 1)
    return "expected exactly one bad line, got " + std::to_string(c.bad_lines.size());
  return c.bad_lines[0].ToString();
}

TEST(RawFrameLog, BadLinesAreNamedAndSkipped) {
  EXPECT_EQ(ErrorOf("{\"unit_id\":1,"),
            "log.jsonl:2: not a JSON object (malformed or truncated line)");
  EXPECT_EQ(ErrorOf("[1,2]"), "log.jsonl:2: expected a JSON object, got [1,2]");
  std::string line = kGood;
  line.replace(line.find("\"u_su\":2000"), 11, "\"u_su\":-3");
  EXPECT_EQ(ErrorOf(line), "log.jsonl:2: markers[0].u_su: expected an integer 0..65535, got -3");
  line = kGood;
  line.replace(line.find("\"intensity\":9"), 13, "\"intensity\":2.5");
  EXPECT_EQ(ErrorOf(line),
            "log.jsonl:2: markers[0].intensity: expected an integer 0..255, got 2.5");
  line = kGood;
  line.replace(line.find("\"detected\":true"), 15, "\"detected\":1");
  EXPECT_EQ(ErrorOf(line), "log.jsonl:2: markers[0].detected: expected true or false, got 1");
  line = kGood;
  line.replace(line.find("\"frame_seq\":5"), 13, "\"frame_seq\":\"5\"");
  EXPECT_EQ(ErrorOf(line), "log.jsonl:2: frame_seq: expected an unsigned integer, got \"5\"");
  line = kGood;
  line.replace(line.find("\"unit_id\":1"), 11, "\"unit_id\":0");
  EXPECT_EQ(ErrorOf(line), "log.jsonl:2: unit_id: expected an integer 1..2147483647, got 0");
  line = kGood;
  line.replace(line.find("\"frame_seq\""), 11, "\"frame_sequence\"");
  EXPECT_NE(ErrorOf(line).find(
                "log.jsonl:2: frame_sequence: unknown key (known keys: unit_id, frame_seq"),
            std::string::npos);
  line = kGood;
  line.replace(line.find(",\"t_sample_ns\":150"), 18, "");
  EXPECT_EQ(ErrorOf(line),
            "log.jsonl:2: markers[0].t_sample_ns: missing (expected an integer "
            "-9223372036854775808..9223372036854775807)");
  EXPECT_EQ(
      ErrorOf(
          R"({"unit_id":1,"frame_seq":5,"t_exposure_start_ns":1,"t_exposure_end_ns":3,"markers":7})"),
      "log.jsonl:2: markers: expected an array, got 7");
}

TEST(RawFrameLog, HeaderProblemsRefuseTheFile) {
  const auto status_of = [](const std::string& text) {
    return ParseRawFrameLog(text, "h.jsonl").status.ToString();
  };
  EXPECT_EQ(status_of(""), "h.jsonl: empty file (expected a header line)");
  EXPECT_EQ(status_of(kGood + "\n"),
            "h.jsonl:1: header: frame_seq: unknown key (known keys: format, version, source)");
  EXPECT_EQ(
      status_of(R"({"format":"lvt-calibration-data","version":1})"),
      "h.jsonl:1: header: format: expected \"lvt-raw-frame-log\", got \"lvt-calibration-data\"");
  EXPECT_EQ(status_of(R"({"format":"lvt-raw-frame-log","version":2})"),
            "h.jsonl:1: header: version: 2 is not supported (this reader knows 1)");
  EXPECT_EQ(status_of("\n\n  \n{oops\n"), "h.jsonl:4: header: not a JSON object");
  const RawFrameLogContents missing = ReadRawFrameLog("/nonexistent/dir/x.jsonl");
  EXPECT_FALSE(missing.usable());
  EXPECT_EQ(missing.status.ToString(), "/nonexistent/dir/x.jsonl: cannot open for reading");
}

TEST(RawFrameLog, BlankLinesCrLfAndATruncatedTail) {
  const std::string text = kHeader + "\r\n\r\n" + kGood + "\r\n\n" + kGood.substr(0, 40);
  const RawFrameLogContents c = ParseRawFrameLog(text, "t.jsonl");
  ASSERT_TRUE(c.usable());
  ASSERT_EQ(c.frames.size(), 1u);
  EXPECT_EQ(c.frames[0].markers[0].v_su, 2100);
  ASSERT_EQ(c.bad_lines.size(), 1u);
  EXPECT_EQ(c.bad_lines[0].line, 5);
}

TEST(RawFrameLog, GarbageNeverThrows) {
  std::mt19937 rng(5);
  const std::string alphabet = "{}[]\":,0123456789-.eE truefalsnu_abcdimkrs\\";
  for (int trial = 0; trial < 3000; ++trial) {
    std::string line = kGood;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % line.size();
      switch (rng() % 3) {
        case 0:
          line[pos] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          line.erase(pos, 1 + rng() % 5);
          break;
        default:
          line.insert(pos, 1, alphabet[rng() % alphabet.size()]);
      }
      if (line.empty()) line = "x";
    }
    RawFrame frame;
    const IoStatus s = ParseRawFrameLine(line, "fuzz", 1, frame);
    if (!s.ok) {
      EXPECT_EQ(s.ToString().rfind("fuzz:1: ", 0), 0u) << s.ToString();
    }
  }
}

}  // namespace
}  // namespace lvt::io
