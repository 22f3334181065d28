// lvt-mirror-controller as a process against lvt-labsim as a process (DDS domain 85, loopback):
// with no camera gateway no CameraFrame arrives, so in TRACK (the start mode) the controller
// holds its mirror and reports FAULT; a MirrorCommand GOTO brings the mirror to the angle and
// MirrorState reports in_position; a GOTO beyond the soft limits is refused and counted in the
// metrics (scraped over HTTP); TRACK again holds where it is. Every wait is bounded.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <regex>
#include <thread>

#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "process_util.h"

namespace lvt::test {
namespace {

using std::chrono::milliseconds;
constexpr int kDomain = 85;

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

// deploy/labs/virtual-lab-2.toml with this test's domain, free metrics ports, no subject.
std::string LabConfig() {
  std::ifstream in(SourceDir() / "deploy/labs/virtual-lab-2.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text = Replace(text, "dds_domain = 0", "dds_domain = " + std::to_string(kDomain));
  text = Replace(
      text,
      "cyclonedds_profile = \"../cyclonedds/loopback.xml\"",
      "cyclonedds_profile = \"" + (SourceDir() / "deploy/cyclonedds/loopback.xml").string() + "\"");
  text = std::regex_replace(text, std::regex("metrics_port = [0-9]+"), "metrics_port = 0");
  text = Replace(text, "scenario = \"walker\"\nseed", "scenario = \"none\"\nseed");
  text = Replace(text,
                 "log_level = \"info\"\nmetrics_address = \"127.0.0.1\"\nmetrics_port = "
                 "0\n\n[services.tracker]",
                 "log_level = \"info\"\nmetrics_address = \"127.0.0.1\"\nmetrics_port = 0\n"
                 "settle_time_s = 0.1\n\n[services.tracker]");
  return text;
}

struct Latest {
  bool have = false;
  lvt_MirrorState state{};
  std::size_t samples = 0;
  std::size_t states = 0;
  // Data-time continuity of the encoder samples carried by the states: every step between
  // consecutive samples should be one encoder period.
  std::int64_t last_sample_ns = -1;
  std::int64_t min_step_ns = std::numeric_limits<std::int64_t>::max();
  std::int64_t max_step_ns = 0;
  void ResetCounts() {
    samples = 0;
    states = 0;
    last_sample_ns = -1;
    min_step_ns = std::numeric_limits<std::int64_t>::max();
    max_step_ns = 0;
  }
};

void Drain(const dds::Reader<lvt_MirrorState>& reader, Latest& latest) {
  for (const auto& s : reader.Take(512)) {
    if (!s.valid() || s.data.unit_id != 1) continue;
    latest.have = true;
    for (std::uint32_t i = 0; i < s.data.samples._length; ++i) {
      const std::int64_t t = s.data.samples._buffer[i].t_ns;
      if (latest.last_sample_ns >= 0) {
        latest.min_step_ns = std::min(latest.min_step_ns, t - latest.last_sample_ns);
        latest.max_step_ns = std::max(latest.max_step_ns, t - latest.last_sample_ns);
      }
      latest.last_sample_ns = t;
    }
    latest.state = s.data;
    latest.state.samples = {};  // the loan ends with the take; keep only the count
    latest.samples += s.data.samples._length;
    ++latest.states;
  }
}

// Polls MirrorState until `done` or the timeout; returns whether `done` happened.
bool WaitState(const dds::Reader<lvt_MirrorState>& reader,
               Latest& latest,
               const std::function<bool(const lvt_MirrorState&)>& done,
               milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    reader.WaitForData(std::chrono::milliseconds(20));
    Drain(reader, latest);
    if (latest.have && done(latest.state)) return true;
  }
  return false;
}

TEST(MirrorControllerService, GotoHoldAndRefusalOverDds) {
  ScratchDir dir("mirror-controller");
  const auto config = dir.Write("lab.toml", LabConfig());
  const std::string domain = std::to_string(kDomain);
  Child labsim({(BinaryDir() / "bin" / "lvt-labsim").string(),
                "--config",
                config.string(),
                "--domain",
                domain});
  Child controller({(BinaryDir() / "bin" / "lvt-mirror-controller").string(),
                    "--config",
                    config.string(),
                    "--instance",
                    "1",
                    "--domain",
                    domain});
  const auto url = controller.WaitForOutput(
      std::regex(R"(metrics http://127\.0\.0\.1:(\d+)/metrics)"), milliseconds(15000));
  ASSERT_TRUE(url.has_value()) << controller.output();
  const int port = std::stoi((*url)[1].str());

  dds::Participant participant(kDomain);
  dds::Topic<lvt_MirrorState> state_topic(participant);
  dds::Topic<lvt_MirrorCommand> command_topic(participant);
  dds::QosOptions deep;
  deep.history_depth = 2000;
  dds::Reader<lvt_MirrorState> states(participant, state_topic, deep);
  dds::Writer<lvt_MirrorCommand> commands(participant, command_topic);
  ASSERT_TRUE(states.WaitForWriters(1, std::chrono::seconds(15)).ok()) << controller.output();
  ASSERT_TRUE(commands.WaitForReaders(1, std::chrono::seconds(15)).ok()) << controller.output();

  // 1. TRACK without frames: FAULT, holding the start angle.
  Latest latest;
  ASSERT_TRUE(WaitState(
      states,
      latest,
      [](const lvt_MirrorState& s) { return s.mode == lvt_MIRROR_FAULT; },
      milliseconds(10000)))
      << controller.output() << labsim.output();
  const double start_angle = latest.state.encoder_angle_rad;
  latest.ResetCounts();
  // Hold for 500 encoder samples (data time, however slowly this machine runs).
  ASSERT_TRUE(WaitState(
      states,
      latest,
      [&](const lvt_MirrorState&) { return latest.samples >= 500; },
      milliseconds(20000)))
      << latest.samples << " samples\n"
      << controller.output();
  EXPECT_EQ(latest.state.mode, lvt_MIRROR_FAULT);
  EXPECT_NEAR(latest.state.encoder_angle_rad, start_angle, 2e-3);
  // MirrorState carries every encoder sample (1 kHz: one per 1e6 ns of lab time), none lost
  // between states and none twice.
  EXPECT_GE(latest.min_step_ns, 990'000) << latest.states << " states";
  EXPECT_LE(latest.max_step_ns, 1'010'000) << latest.states << " states";

  // 2. GOTO 0.8 rad: gets there and reports in_position.
  lvt_MirrorCommand goto_cmd{};
  goto_cmd.unit_id = 1;
  goto_cmd.seq = 1;
  goto_cmd.mode = lvt_MIRROR_GOTO;
  goto_cmd.target_angle_rad = 0.8;
  ASSERT_TRUE(dds::SetString(goto_cmd.issuer, "test").ok());
  ASSERT_TRUE(commands.Write(goto_cmd).ok());
  EXPECT_TRUE(WaitState(
      states,
      latest,
      [](const lvt_MirrorState& s) {
        return s.mode == lvt_MIRROR_GOTO && s.in_position &&
               std::abs(s.encoder_angle_rad - 0.8) < 1e-3;
      },
      milliseconds(8000)))
      << "angle " << latest.state.encoder_angle_rad << " mode " << latest.state.mode << "\n"
      << controller.output();
  EXPECT_NEAR(latest.state.target_angle_rad, 0.8, 1e-9);

  // 3. GOTO beyond the soft limit (+3.1 rad): refused, counted, the mirror stays.
  lvt_MirrorCommand bad = goto_cmd;
  bad.seq = 2;
  bad.target_angle_rad = 3.5;
  ASSERT_TRUE(commands.Write(bad).ok());
  std::optional<double> refused;
  const auto scrape_deadline = Clock::now() + milliseconds(5000);
  while (Clock::now() < scrape_deadline) {
    if (const auto scrape = HttpGet(port, "/metrics")) {
      refused =
          MetricValue(*scrape, "lvt_mirror_commands_refused_total{reason=\"beyond_soft_limits\"}");
      if (refused && *refused >= 1.0) break;
    }
    std::this_thread::sleep_for(milliseconds(100));
  }
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(*refused, 1.0);
  Drain(states, latest);
  EXPECT_EQ(latest.state.mode, lvt_MIRROR_GOTO);
  EXPECT_NEAR(latest.state.encoder_angle_rad, 0.8, 1e-3);
  EXPECT_TRUE(controller
                  .WaitForOutput(std::regex(R"(seq 2 from "test" refused \(beyond_soft_limits\))"),
                                 milliseconds(3000))
                  .has_value())
      << controller.output();

  // 4. TRACK again, still no frames: holds at 0.8 and says FAULT.
  lvt_MirrorCommand track = goto_cmd;
  track.seq = 3;
  track.mode = lvt_MIRROR_TRACK;
  ASSERT_TRUE(commands.Write(track).ok());
  EXPECT_TRUE(WaitState(
      states,
      latest,
      [](const lvt_MirrorState& s) { return s.mode == lvt_MIRROR_FAULT; },
      milliseconds(3000)));
  latest.ResetCounts();
  EXPECT_TRUE(WaitState(
      states,
      latest,
      [&](const lvt_MirrorState&) { return latest.samples >= 300; },
      milliseconds(20000)));
  EXPECT_EQ(latest.state.mode, lvt_MIRROR_FAULT);
  EXPECT_NEAR(latest.state.encoder_angle_rad, 0.8, 2e-3);
  const auto scrape = HttpGet(port, "/metrics");
  ASSERT_TRUE(scrape.has_value());
  EXPECT_GE(MetricValue(*scrape, "lvt_mirror_stale_frame_holds_total").value_or(0.0), 2.0);
  EXPECT_GE(MetricValue(*scrape, "lvt_mirror_commands_accepted_total").value_or(0.0), 2.0);
  EXPECT_GT(MetricValue(*scrape, "lvt_mirror_encoder_samples_total").value_or(0.0), 500.0);

  controller.Signal(SIGTERM);
  labsim.Signal(SIGTERM);
  const auto c_status = controller.Wait(milliseconds(10000));
  const auto l_status = labsim.Wait(milliseconds(10000));
  ASSERT_TRUE(c_status.has_value());
  ASSERT_TRUE(l_status.has_value());
  EXPECT_EQ(*c_status, 0) << controller.output();
}

// A bad [services.mirror_controller] key is refused at start (exit 78) naming the key.
TEST(MirrorControllerService, BadKeysAreRefusedNamingThem) {
  ScratchDir dir("mirror-controller-keys");
  std::string text = LabConfig();
  text = Replace(text,
                 "settle_time_s = 0.1\n",
                 "settle_time_s = 0.1\ntrack_gain_per_s = -3.0\ntrack_centre = \"middle\"\n");
  const auto config = dir.Write("lab.toml", text);
  Child controller({(BinaryDir() / "bin" / "lvt-mirror-controller").string(),
                    "--config",
                    config.string(),
                    "--instance",
                    "2",
                    "--domain",
                    std::to_string(kDomain + 1)});
  const auto status = controller.Wait(milliseconds(15000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 78) << controller.output();
  EXPECT_NE(controller.output().find("services.mirror_controller.track_gain_per_s"),
            std::string::npos)
      << controller.output();
  EXPECT_NE(controller.output().find("services.mirror_controller.track_centre: expected"),
            std::string::npos)
      << controller.output();
}

}  // namespace
}  // namespace lvt::test
