// A secure lab on loopback (issue 16, docs/operations.md "Securing a lab"): the demo's
// calibrated 2-unit lab with [lab.security] mode = "secure" and a PKI from `lvt pki init`,
// run by `lvt up`. Checked: the services track; a participant without credentials receives
// no sample of any topic and its MirrorCommand moves no mirror, while the operator's does;
// a valid identity without the grant cannot create the command topic; a tampered
// permissions file and a missing key are refused at start with exit 78 and a message that
// names the identity and the file, and `lvt pki check` finds the tampering.
//
// Domain 131, metrics ports 19700-19799 (docs/architecture.md).
#include "dds/security.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>

#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "process_util.h"

namespace {

namespace fs = std::filesystem;
using lvt::test::BinaryDir;
using lvt::test::Child;
using lvt::test::Clock;
using lvt::test::ReadText;
using lvt::test::RunToEnd;
using lvt::test::SourceDir;
using namespace std::chrono_literals;

constexpr int kDomain = 131;

std::string Lvt() { return (BinaryDir() / "bin" / "lvt").string(); }

class SecureLab : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = lvt::test::ScratchFolder("deploy-security", "lab");
    // The demo calibrates the lab and writes a run config that `lvt up` can start.
    const auto [demo_code, demo_out] = lvt::test::CalibrateLab(
        dir_, SourceDir() / "deploy" / "labs" / "virtual-lab-2.toml", kDomain, 19700);
    ASSERT_EQ(demo_code, 0) << demo_out;
    lab_ = dir_ / "run" / "lab.toml";
    std::ofstream(lab_, std::ios::app)
        << "\n[lab.security]\nmode = \"secure\"\npki_dir = \"pki\"\n";
    const auto [init_code, init_out] = RunToEnd({Lvt(), "pki", "init", "--lab", lab_.string()});
    ASSERT_EQ(init_code, 0) << init_out;
    const auto [check_code, check_out] = RunToEnd({Lvt(), "pki", "check", "--lab", lab_.string()});
    ASSERT_EQ(check_code, 0) << check_out;
  }

  static lvt::dds::SecurityFiles Identity(const std::string& name) {
    return lvt::dds::IdentityFiles(dir_ / "run" / "pki", name);
  }

  static std::string Probe(const std::vector<std::string>& extra) {
    std::vector<std::string> argv = {(BinaryDir() / "tests" / "lvt_dds_probe").string(),
                                     "domain=" + std::to_string(kDomain)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const auto [code, out] = RunToEnd(argv, 60s);
    EXPECT_EQ(code, 0) << out;
    EXPECT_NE(out.find("DONE"), std::string::npos) << out;
    return out;
  }

  static inline fs::path dir_;
  static inline fs::path lab_;
};

// "RECEIVED <topic> <n>" of a probe's output; -1 when the topic is not listed.
long Received(const std::string& out, const std::string& topic) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex("RECEIVED " + topic + " ([0-9]+)"))) return -1;
  return std::stol(m[1]);
}

TEST_F(SecureLab, ServicesTrackAndOutsidersGetNothing) {
  ASSERT_TRUE(fs::exists(lab_));
  Child up({Lvt(), "up", lab_.string()});
  const lvt::dds::SecurityFiles op = Identity("operator");
  lvt::dds::Participant participant(kDomain, "", &op);
  lvt::dds::Topic<lvt_Markers3D> markers_topic(participant);
  lvt::dds::Reader<lvt_Markers3D> markers(participant, markers_topic);
  lvt::dds::Topic<lvt_MirrorState> mirror_topic(participant);
  lvt::dds::Reader<lvt_MirrorState> mirrors(participant, mirror_topic);
  // The services work: the operator sees tracked markers.
  bool tracked = false;
  for (const auto deadline = Clock::now() + 90s; !tracked && Clock::now() < deadline;) {
    markers.WaitForData(200ms);
    for (const auto& s : markers.Take()) tracked |= s.valid() && s.data.markers._length > 0;
  }
  ASSERT_TRUE(tracked) << "no Markers3D with points on the secure lab; lvt up:\n"
                       << (up.Pump(100ms), up.output());

  // `lvt status` sees the secure lab as the operator: labsim, 2 gateways, 2 controllers,
  // tracker, recorder.
  const auto [status_code, status_out] =
      RunToEnd({Lvt(), "status", "--config", lab_.string(), "--wait", "3"});
  EXPECT_EQ(status_code, 0) << status_out;
  EXPECT_NE(status_out.find("7 live service instance(s)"), std::string::npos) << status_out;

  // Without credentials: nothing arrives, and a HOLD for unit 1 moves no mirror.
  const std::string outsider = Probe({"seconds=4", "command_unit=1"});
  int states = 0;
  int held = 0;
  for (const auto& s : mirrors.Take(4096)) {
    if (!s.valid() || s.data.unit_id != 1) continue;
    ++states;
    held += s.data.mode == lvt_MIRROR_HOLD ? 1 : 0;
  }
  std::cout << "[measured] outsider probe:\n" << outsider;
  lvt::dds::ForEachTopicType([&]<typename T>() {
    const std::string topic = lvt::dds::TopicTraits<T>::kName;
    EXPECT_EQ(Received(outsider, topic), 0)
        << topic << " reached a participant without credentials";
  });
  EXPECT_NE(outsider.find("COMMANDS_WRITTEN"), std::string::npos) << outsider;
  EXPECT_GT(states, 0) << "no MirrorState of unit 1 while the outsider probed";
  EXPECT_EQ(held, 0) << "the outsider's MirrorCommand reached mirror_controller@1";

  // A lab identity without the grant (a camera gateway's) cannot even create the topic,
  // though it reads what it is granted.
  const std::string gateway = Probe({"seconds=2",
                                     "command_unit=1",
                                     "pki=" + (dir_ / "run" / "pki").string(),
                                     "identity=camera_gateway-1"});
  EXPECT_NE(gateway.find("REFUSED_TOPIC MirrorCommand"), std::string::npos) << gateway;
  EXPECT_NE(gateway.find("REFUSED_WRITER MirrorCommand"), std::string::npos) << gateway;
  EXPECT_GT(Received(gateway, "CameraRaw"), 0) << gateway;

  // The operator's HOLD does reach the controller: the path the outsider was denied works.
  lvt::dds::Topic<lvt_MirrorCommand> command_topic(participant);
  lvt::dds::Writer<lvt_MirrorCommand> commands(participant, command_topic);
  ASSERT_TRUE(commands.WaitForReaders(1, 30s).ok()) << "no mirror controller matched";
  bool operator_held = false;
  std::uint64_t seq = 1000;
  for (const auto deadline = Clock::now() + 30s; !operator_held && Clock::now() < deadline;) {
    lvt_MirrorCommand command{};
    command.unit_id = 1;
    command.seq = ++seq;
    command.mode = lvt_MIRROR_HOLD;
    (void)lvt::dds::SetString(command.issuer, "operator");
    ASSERT_TRUE(commands.Write(command).ok());
    mirrors.WaitForData(200ms);
    for (const auto& s : mirrors.Take(4096)) {
      operator_held |= s.valid() && s.data.unit_id == 1 && s.data.mode == lvt_MIRROR_HOLD;
    }
  }
  EXPECT_TRUE(operator_held) << "the operator's MirrorCommand HOLD never showed in MirrorState";
  up.Signal(SIGTERM);
  EXPECT_EQ(up.Wait(60s), 0) << up.output();
}

TEST_F(SecureLab, TamperedOrMissingCredentialsAreRefusedAtStart) {
  ASSERT_TRUE(fs::exists(lab_));
  const fs::path pki = dir_ / "run" / "pki";
  const fs::path bad_pki = dir_ / "run" / "pki-tampered";
  fs::remove_all(bad_pki);
  fs::copy(pki, bad_pki, fs::copy_options::recursive);
  // The classic escalation: the tracker's signed permissions edited to let it command mirrors.
  const fs::path permissions = lvt::dds::IdentityFiles(bad_pki, "tracker").permissions;
  std::string text = ReadText(permissions);
  const std::string grant = "<topic>Markers3D</topic>";
  ASSERT_NE(text.find(grant), std::string::npos);
  text.replace(text.find(grant), grant.size(), "<topic>MirrorCommand</topic>");
  std::ofstream(permissions) << text;
  fs::remove(lvt::dds::IdentityFiles(bad_pki, "recorder").private_key);
  std::string lab_text = ReadText(lab_);
  lab_text.replace(lab_text.find("pki_dir = \"pki\""), 15, "pki_dir = \"pki-tampered\"");
  const fs::path bad_lab = dir_ / "run" / "lab-tampered.toml";
  std::ofstream(bad_lab) << lab_text;

  const auto [tracker_code, tracker_out] =
      RunToEnd({(BinaryDir() / "bin" / "lvt-tracker").string(), "--config", bad_lab.string()});
  EXPECT_EQ(tracker_code, 78) << tracker_out;
  EXPECT_NE(tracker_out.find("DDS Security refused identity tracker"), std::string::npos)
      << tracker_out;
  EXPECT_NE(tracker_out.find(permissions.string()), std::string::npos) << tracker_out;

  const auto [recorder_code, recorder_out] =
      RunToEnd({(BinaryDir() / "bin" / "lvt-recorder").string(), "--config", bad_lab.string()});
  EXPECT_EQ(recorder_code, 78) << recorder_out;
  EXPECT_NE(recorder_out.find("identity recorder's private key"), std::string::npos)
      << recorder_out;

  const auto [check_code, check_out] = RunToEnd({Lvt(), "pki", "check", "--lab", bad_lab.string()});
  EXPECT_EQ(check_code, 1) << check_out;
  EXPECT_NE(check_out.find("tracker: permissions not signed"), std::string::npos) << check_out;
  EXPECT_NE(check_out.find("recorder: missing private key"), std::string::npos) << check_out;
}

}  // namespace
