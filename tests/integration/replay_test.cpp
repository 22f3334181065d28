// Replay-driven tests (issue 13) on a committed recording of the virtual lab
// (tests/data/replay-walk, PROVENANCE there), domain 107:
//  - `lvt track` of the recording equals the committed golden Markers3D (golden-markers3d.csv)
//    within 1 um: a change that alters the tracker's numbers shows as a failing diff, and
//    LVT_UPDATE_GOLDEN=1 rewrites the file for review when the change is intended;
//  - `lvt replay` of the same recording into a running lvt-tracker gives the solutions
//    `lvt track` gives, instant for instant (positions within 1e-9 m).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "dds/cdr.h"
#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "process_util.h"
#include "recording/recording_file.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using lvt::test::Child;

constexpr int kDomain = 107;

fs::path Data() { return lvt::test::SourceDir() / "tests" / "data" / "replay-walk"; }
std::string Lvt() { return (lvt::test::BinaryDir() / "bin" / "lvt").string(); }

struct Point {
  int quality = 0;
  double x = 0, y = 0, z = 0;
};
// Instant (t_ns) -> marker id -> point.
using Solutions = std::map<std::int64_t, std::map<int, Point>>;
// The instants solved with a frame of every unit and none stale: the ones whose solution does
// not depend on the live tracker's timing (deadline events, staleness), which only a run
// in real time has and `lvt track` does not model.
using Complete = std::set<std::int64_t>;

void Add(const lvt_Markers3D& m, Solutions& out, Complete* complete = nullptr) {
  auto& instant = out[m.t_ns];
  for (const lvt_Marker3D& p : lvt::dds::ViewSequence(m.markers))
    instant[p.marker_id] = {
        static_cast<int>(p.quality), p.position_m[0], p.position_m[1], p.position_m[2]};
  if (complete != nullptr && m.units_used._length == 2 && m.units_stale._length == 0)
    complete->insert(m.t_ns);
}

Solutions ReadMarkers(const fs::path& file, Complete* complete = nullptr) {
  std::string error;
  const auto recording = lvt::recording::RecordingFile::Open(file, &error);
  EXPECT_NE(recording, nullptr) << error;
  Solutions out;
  if (recording == nullptr) return out;
  lvt::dds::DecodedSample<lvt_Markers3D> sample;
  (void)recording->ForEach({"Markers3D"}, [&](const auto&, const lvt::mcap::MessageView& m) {
    EXPECT_TRUE(sample.Decode(m.data).ok());
    Add(sample.get(), out, complete);
    return true;
  });
  return out;
}

// One row per reconstructed marker: t_ns,marker_id,quality,x_mm,y_mm,z_mm (4 decimals: 0.1 um);
// an instant solved with no marker is a row with only its t_ns.
std::string Csv(const Solutions& s) {
  std::ostringstream out;
  out << "t_ns,marker_id,quality,x_mm,y_mm,z_mm\n" << std::fixed << std::setprecision(4);
  for (const auto& [t, markers] : s) {
    if (markers.empty()) out << t << ",,,,,\n";  // an instant solved with no marker
    for (const auto& [id, p] : markers)
      out << t << ',' << id << ',' << p.quality << ',' << p.x * 1e3 << ',' << p.y * 1e3 << ','
          << p.z * 1e3 << '\n';
  }
  return out.str();
}

Solutions ParseCsv(const std::string& text) {
  Solutions out;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string f[6];
    for (auto& field : f) std::getline(row, field, ',');
    auto& instant = out[std::stoll(f[0])];
    if (f[1].empty()) continue;  // an instant with no marker
    instant[std::stoi(f[1])] = {
        std::stoi(f[2]), std::stod(f[3]) * 1e-3, std::stod(f[4]) * 1e-3, std::stod(f[5]) * 1e-3};
  }
  return out;
}

// Differences beyond `tolerance_m`, at most 10 described.
std::vector<std::string> Compare(const Solutions& want,
                                 const Solutions& got,
                                 double tolerance_m,
                                 bool only_common_instants) {
  std::vector<std::string> diffs;
  const auto note = [&](const std::string& d) {
    if (diffs.size() < 10) diffs.push_back(d);
  };
  for (const auto& [t, markers] : want) {
    const auto g = got.find(t);
    if (g == got.end()) {
      if (!only_common_instants) note("instant " + std::to_string(t) + " missing");
      continue;
    }
    for (const auto& [id, p] : markers) {
      const auto q = g->second.find(id);
      if (q == g->second.end()) {
        note("instant " + std::to_string(t) + " marker " + std::to_string(id) + " missing");
        continue;
      }
      const double d = std::hypot(p.x - q->second.x, p.y - q->second.y, p.z - q->second.z);
      if (p.quality != q->second.quality || d > tolerance_m)
        note("instant " + std::to_string(t) + " marker " + std::to_string(id) + ": quality " +
             std::to_string(q->second.quality) + " (want " + std::to_string(p.quality) +
             "), moved " + std::to_string(d * 1e3) + " mm");
    }
    if (g->second.size() != markers.size())
      note("instant " + std::to_string(t) + ": " + std::to_string(g->second.size()) +
           " markers (want " + std::to_string(markers.size()) + ")");
  }
  if (!only_common_instants && got.size() != want.size())
    note(std::to_string(got.size()) + " instants (want " + std::to_string(want.size()) + ")");
  return diffs;
}

// On every instant `live` solved with all units and none stale, `live` and `offline` agree to
// 1e-9 m; such instants are most of them (85-95 % seen; at least half asked, since staleness
// spells grow on a loaded machine).
void ExpectSameOnCompleteInstants(const std::string& what,
                                  const Solutions& offline,
                                  const Solutions& live,
                                  const Complete& complete) {
  Solutions offline_complete, live_complete;
  // The recording was cut from a run: its first instants lack the mirror states from before
  // the cut, and whether they are solved depends on which came first (over past the tracker's
  // max_wait, 100 ms). The reflection correction takes each marker's LED axis from its body's
  // pose of the last 100 ms, and that pose came from points corrected with the axes before
  // it: a chain of state the cut run starts without; here it caught up within a quarter of a
  // second (one foot marker differed by 16 mm from 100 to 115 ms).
  const std::int64_t warm_up_end = offline.empty() ? 0 : offline.begin()->first + 250'000'000;
  for (std::int64_t t : complete) {
    if (!offline.count(t) || t < warm_up_end) continue;
    offline_complete[t] = offline.at(t);
    live_complete[t] = live.at(t);
  }
  std::cout << "[measured] " << what << ": " << live.size() << " instants, " << complete.size()
            << " with every unit and none stale, " << offline_complete.size()
            << " of them also from lvt track (" << offline.size() << " instants)\n";
  EXPECT_GE(static_cast<double>(offline_complete.size()), 0.5 * static_cast<double>(offline.size()))
      << what << ": too few instants solved with every unit to compare";
  std::size_t differing = 0;
  for (const auto& [t, markers] : offline_complete)
    differing += !Compare({{t, markers}}, {{t, live_complete.at(t)}}, 1e-9, false).empty();
  std::cout << "[measured] " << what << ": " << differing << " of those instants differ\n";
  for (const auto& d : Compare(offline_complete, live_complete, 1e-9, false)) ADD_FAILURE() << d;
}

Solutions TrackOffline(const fs::path& scratch) {
  const fs::path out = scratch / "track.mcap";
  Child track({Lvt(),
               "track",
               (Data() / "recording.mcap").string(),
               "--lab",
               (Data() / "lab.toml").string(),
               "--output",
               out.string()});
  const auto code = track.Wait(120s);
  EXPECT_TRUE(code.has_value());
  EXPECT_EQ(code.value_or(-1), 0) << track.output();
  return ReadMarkers(out);
}

TEST(Replay, TrackingTheRecordingGivesTheGoldenOutput) {
  const fs::path scratch = lvt::test::ScratchFolder("integration-replay", "golden");
  const Solutions got = TrackOffline(scratch);
  ASSERT_GT(got.size(), 300u) << "the 2 s recording has ~400 instants";
  std::ofstream(scratch / "markers3d.csv") << Csv(got);
  const fs::path golden = Data() / "golden-markers3d.csv";
  if (std::getenv("LVT_UPDATE_GOLDEN") != nullptr) {
    std::ofstream(golden) << Csv(got);
    GTEST_SKIP() << "rewrote " << golden << ": review the diff before committing";
  }
  std::ifstream in(golden);
  ASSERT_TRUE(in) << golden;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto diffs = Compare(ParseCsv(text), got, 1e-6, false);
  for (const auto& d : diffs) ADD_FAILURE() << d;
  if (!diffs.empty())
    std::cout << "the tracker's output changed; if intended: cp " << (scratch / "markers3d.csv")
              << " " << golden << " (or LVT_UPDATE_GOLDEN=1) and review the diff\n";
}

TEST(Replay, TheLiveTrackerOnAReplayGivesWhatLvtTrackGives) {
  const fs::path scratch = lvt::test::ScratchFolder("integration-replay", "live");
  const Solutions offline = TrackOffline(scratch);
  ASSERT_GT(offline.size(), 300u);

  lvt::dds::Participant participant(kDomain);
  lvt::dds::Topic<lvt_Markers3D> topic(participant);
  lvt::dds::QosOptions keep;
  keep.keep_all = true;
  lvt::dds::Reader<lvt_Markers3D> reader(participant, topic, keep);
  lvt::runtime::SubprocessOptions log_to_file;
  log_to_file.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  log_to_file.output_file = scratch / "tracker.log";
  Child tracker({(lvt::test::BinaryDir() / "bin" / "lvt-tracker").string(),
                 "--config",
                 (Data() / "lab.toml").string(),
                 "--domain",
                 std::to_string(kDomain)},
                log_to_file);
  ASSERT_TRUE(reader.WaitForWriters(1, 30s).ok()) << "the tracker did not start";
  Child replay({Lvt(),
                "replay",
                (Data() / "recording.mcap").string(),
                "--domain",
                std::to_string(kDomain),
                "--topics",
                "CameraFrame,MirrorState",
                "--wait",
                "30"});
  const auto code = replay.Wait(120s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << replay.output();

  // Everything the tracker will publish: until nothing new came for a second.
  Solutions live;
  Complete live_complete;
  auto quiet_since = std::chrono::steady_clock::now();
  const auto give_up = quiet_since + 60s;
  while (std::chrono::steady_clock::now() - quiet_since < 1s &&
         std::chrono::steady_clock::now() < give_up) {
    bool any = false;
    for (const auto& s : reader.Take(256)) {
      if (!s.valid()) continue;
      Add(s.data, live, &live_complete);
      any = true;
    }
    if (any) quiet_since = std::chrono::steady_clock::now();
    (void)reader.WaitForData(100ms);
  }
  tracker.Signal(SIGTERM);
  (void)tracker.Wait(20s);

  ExpectSameOnCompleteInstants("the live tracker on the replay", offline, live, live_complete);
}

// The acceptance's "lvt track gives the same solutions as the live tracker did": the recording
// holds the Markers3D the live tracker published while it was made.
TEST(Replay, LvtTrackGivesWhatTheRecordedLiveTrackerGave) {
  const fs::path scratch = lvt::test::ScratchFolder("integration-replay", "recorded");
  const Solutions offline = TrackOffline(scratch);
  Complete recorded_complete;
  const Solutions recorded = ReadMarkers(Data() / "recording.mcap", &recorded_complete);
  ASSERT_GT(recorded.size(), 300u);
  ExpectSameOnCompleteInstants("the recorded live tracker", offline, recorded, recorded_complete);
}

// Bad input to `lvt track` and `lvt replay`: a foreign file, a missing one, a recording cut
// off or with a damaged chunk. Each gets one message naming the file, an exit code (never a
// crash), and a damaged recording still gives what it holds.
TEST(Replay, BadFilesGetOneClearMessageAndNoCrash) {
  const fs::path scratch = lvt::test::ScratchFolder("integration-replay", "bad-input");
  std::ifstream in(Data() / "recording.mcap", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 600000u);
  const fs::path cut = scratch / "cut.mcap", damaged = scratch / "damaged.mcap";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  std::string flipped = bytes;
  for (std::size_t i = bytes.size() / 3; i < bytes.size() / 3 + 64; ++i) flipped[i] ^= 0x5a;
  std::ofstream(damaged, std::ios::binary) << flipped;
  struct Case {
    fs::path file;
    bool usable;  // still holds messages to track
  };
  const Case cases[] = {{Data() / "lab.toml", false},
                        {scratch / "no-such.mcap", false},
                        {cut, true},
                        {damaged, true}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file.string());
    Child track({Lvt(),
                 "track",
                 c.file.string(),
                 "--lab",
                 (Data() / "lab.toml").string(),
                 "--output",
                 (scratch / "out.mcap").string()});
    const auto track_code = track.Wait(120s);
    ASSERT_TRUE(track_code.has_value());
    EXPECT_LT(*track_code, 128) << "killed by a signal: " << track.output();
    EXPECT_EQ(*track_code, c.usable ? 0 : 2) << track.output();
    EXPECT_NE(track.output().find(c.file.string()), std::string::npos) << track.output();
    Child replay({Lvt(),
                  "replay",
                  c.file.string(),
                  "--domain",
                  std::to_string(kDomain),
                  "--max",
                  "--wait",
                  "0",
                  "--topics",
                  "MirrorState"});
    const auto replay_code = replay.Wait(120s);
    ASSERT_TRUE(replay_code.has_value());
    EXPECT_LT(*replay_code, 128) << "killed by a signal: " << replay.output();
    if (!c.usable) {
      EXPECT_EQ(*replay_code, 2) << replay.output();
      EXPECT_NE(replay.output().find(c.file.string()), std::string::npos) << replay.output();
    }
  }
}

}  // namespace
