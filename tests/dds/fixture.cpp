// lvt_dds_fixture: small publisher programs for the DDS tests between real processes.
// Usage: lvt_dds_fixture <mode> key=value...
//   frames       domain= units=1,2,3 count= rate_hz= linger_s=   CameraFrame per unit
//   calibration  domain= unit= version= linger_s=                one UnitCalibration (durable)
//   status       domain= service= instance= lease_s= rate_hz=    ServiceStatus until SIGTERM
//   alive        domain= unit= lease_s= rate_hz=                 MirrorState until killed
// Progress lines on stdout ("MATCHED", "DONE", "WRITTEN", "PUBLISHING", "WRITING") let the
// test synchronise. The fixture dies with its parent (PR_SET_PDEATHSIG): no orphans.
#include <signal.h>
#include <sys/prctl.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dds/entities.h"
#include "dds/service_status.h"
#include "dds/topics.h"
#include "fixture_samples.h"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using Args = std::map<std::string, std::string>;

std::string Get(const Args& a, const std::string& k, const std::string& def = "") {
  auto it = a.find(k);
  return it == a.end() ? def : it->second;
}
double GetD(const Args& a, const std::string& k, double def) {
  auto it = a.find(k);
  return it == a.end() ? def : std::stod(it->second);
}

void Say(const char* line) {
  std::cout << line << std::endl;  // flushed: the test is waiting for it
}

void SleepFor(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

int Frames(const Args& a, lvt::dds::Participant& p) {
  std::vector<int> units;
  std::stringstream ss(Get(a, "units", "1"));
  for (std::string u; std::getline(ss, u, ',');) units.push_back(std::stoi(u));
  const int count = static_cast<int>(GetD(a, "count", 10));
  const double rate_hz = GetD(a, "rate_hz", 100);
  lvt::dds::Topic<lvt_CameraFrame> topic(p);
  lvt::dds::QosOptions q;
  q.rate_hz = rate_hz;
  lvt::dds::Writer<lvt_CameraFrame> writer(p, topic, q);
  if (!writer.WaitForReaders(1, std::chrono::seconds(20)).ok()) return 3;
  Say("MATCHED");
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  auto next = std::chrono::steady_clock::now();
  for (int i = 0; i < count && !g_stop; ++i) {
    for (int unit : units) {
      lvt::test::MakeFrame(unit, static_cast<uint64_t>(i), markers, frame);
      if (auto s = writer.Write(frame); !s.ok()) {
        std::cerr << s.message() << "\n";
        return 4;
      }
    }
    next += std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate_hz));
    std::this_thread::sleep_until(next);
  }
  if (!writer.WaitForAcks(std::chrono::seconds(10)).ok()) return 5;
  Say("DONE");
  for (double t = 0; t < GetD(a, "linger_s", 0) && !g_stop; t += 0.01) SleepFor(0.01);
  return 0;
}

int Calibration(const Args& a, lvt::dds::Participant& p) {
  lvt::dds::Topic<lvt_UnitCalibration> topic(p);
  lvt::dds::Writer<lvt_UnitCalibration> writer(p, topic);
  lvt::test::CalibrationStorage storage;
  lvt_UnitCalibration c{};
  lvt::test::MakeCalibration(std::stoi(Get(a, "unit", "1")),
                             static_cast<uint32_t>(std::stoul(Get(a, "version", "1"))),
                             storage,
                             c);
  if (auto s = writer.Write(c); !s.ok()) {
    std::cerr << s.message() << "\n";
    return 4;
  }
  Say("WRITTEN");
  for (double t = 0; t < GetD(a, "linger_s", 30) && !g_stop; t += 0.01) SleepFor(0.01);
  return 0;
}

int StatusMode(const Args& a, lvt::dds::Participant& p) {
  lvt::dds::ServiceIdentity id{
      Get(a, "service", "fixture"), std::stoi(Get(a, "instance", "0")), "test", "cafe"};
  const double rate_hz = GetD(a, "rate_hz", 5);
  lvt::dds::ServiceStatusPublisher pub(p, id, GetD(a, "lease_s", 1.0), rate_hz);
  bool first = true;
  while (!g_stop) {
    if (auto s = pub.Publish(lvt_SERVICE_RUNNING, "fixture running"); !s.ok()) {
      std::cerr << s.message() << "\n";
      return 4;
    }
    if (first) Say("PUBLISHING");
    first = false;
    SleepFor(1.0 / rate_hz);
  }
  (void)pub.Publish(lvt_SERVICE_STOPPING, "SIGTERM");
  (void)pub.writer().WaitForAcks(std::chrono::seconds(1));
  return 0;
}

int Alive(const Args& a, lvt::dds::Participant& p) {
  lvt::dds::Topic<lvt_MirrorState> topic(p);
  lvt::dds::QosOptions q;
  q.liveliness_lease_s = GetD(a, "lease_s", 0.5);
  const double rate_hz = GetD(a, "rate_hz", 50);
  lvt::dds::Writer<lvt_MirrorState> writer(p, topic, q);
  lvt_MirrorState m{};
  m.unit_id = std::stoi(Get(a, "unit", "1"));
  m.mode = lvt_MIRROR_TRACK;
  bool first = true;
  while (!g_stop) {
    m.t_ns = dds_time();
    m.encoder_angle_rad = 0.001 * static_cast<double>(m.seq);
    if (auto s = writer.Write(m); !s.ok()) return 4;
    ++m.seq;
    if (first) Say("WRITING");
    first = false;
    SleepFor(1.0 / rate_hz);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  signal(SIGTERM, OnSignal);
  signal(SIGINT, OnSignal);
  if (argc < 2) {
    std::cerr << "usage: lvt_dds_fixture frames|calibration|status|alive key=value...\n";
    return 2;
  }
  Args args;
  for (int i = 2; i < argc; ++i) {
    std::string kv(argv[i]);
    const auto eq = kv.find('=');
    if (eq == std::string::npos) return 2;
    args[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  try {
    lvt::dds::Participant participant(std::stoi(Get(args, "domain", "10")));
    const std::string mode = argv[1];
    if (mode == "frames") return Frames(args, participant);
    if (mode == "calibration") return Calibration(args, participant);
    if (mode == "status") return StatusMode(args, participant);
    if (mode == "alive") return Alive(args, participant);
    std::cerr << "unknown mode " << mode << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "lvt_dds_fixture: " << e.what() << "\n";
    return 1;
  }
}
