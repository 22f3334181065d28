// lvt_dds_probe: a participant that tries to read every lab topic and, if asked, to command
// a mirror, for deploy/security (a secure lab seen from outside and from inside); or, with
// watch=1, one that follows the tracker for deploy/two_hosts.
// Usage: lvt_dds_probe domain=D seconds=S [pki=DIR identity=NAME] [command_unit=U]
//        lvt_dds_probe domain=D seconds=S watch=1 frame_rate_hz=F
// Without pki= it is plain (no credentials). It prints, one per line:
//   REFUSED_TOPIC <topic> | REFUSED_READER <topic> | REFUSED_WRITER MirrorCommand
//   COMMANDS_WRITTEN <n>          (MIRROR_HOLD for command_unit, issuer "probe")
//   RECEIVED <topic> <samples>    for every topic it could read (from other participants)
//   DONE
// watch=1 prints instead, CLOCK_MONOTONIC ns first (the test's clock too, same machine):
//   MARKERS <mono_ns> units=<units_used, comma-separated> n=<markers>   per Markers3D
//   DEADLINE <mono_ns> total=<n> unit=<u> since_last_frame_ns=<ns>   when the CameraFrame deadline
//                   (1.5 frame periods of F, as the tracker requests it) was missed again,
//                   the unit, and how long after its newest CameraFrame taken (polled
//                   every ~1 ms)
// It dies with its parent (PR_SET_PDEATHSIG).
#include <signal.h>
#include <sys/prctl.h>

#include <chrono>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "dds/entities.h"
#include "dds/sample_util.h"
#include "dds/security.h"
#include "dds/topics.h"

namespace {

using Args = std::map<std::string, std::string>;

struct TopicProbe {
  std::string name;
  // Samples with data taken since the last call, not counting those of the writer `own`
  // (the probe's own MirrorCommands arrive at its own reader).
  std::function<std::size_t(dds_instance_handle_t own)> take_valid;
  std::size_t received = 0;
};

template <typename T>
std::optional<TopicProbe> OpenProbe(const lvt::dds::Participant& participant) {
  const std::string name = lvt::dds::TopicTraits<T>::kName;
  std::shared_ptr<lvt::dds::Topic<T>> topic;
  try {
    topic = std::make_shared<lvt::dds::Topic<T>>(participant);
  } catch (const std::exception&) {
    std::cout << "REFUSED_TOPIC " << name << std::endl;
    return std::nullopt;
  }
  try {
    auto reader = std::make_shared<lvt::dds::Reader<T>>(participant, *topic);
    return TopicProbe{name, [topic, reader](dds_instance_handle_t own) {
                        std::size_t n = 0;
                        for (const auto& s : reader->Take(256)) {
                          n += s.info.valid_data && s.info.publication_handle != own ? 1 : 0;
                        }
                        return n;
                      }};
  } catch (const std::exception&) {
    std::cout << "REFUSED_READER " << name << std::endl;
    return std::nullopt;
  }
}

std::int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int Watch(const lvt::dds::Participant& participant, double seconds, double frame_rate_hz) {
  lvt::dds::Topic<lvt_Markers3D> markers_topic(participant);
  lvt::dds::Reader<lvt_Markers3D> markers(participant, markers_topic);
  lvt::dds::QosOptions frame_qos;
  frame_qos.rate_hz = frame_rate_hz;
  lvt::dds::Topic<lvt_CameraFrame> frame_topic(participant);
  lvt::dds::Reader<lvt_CameraFrame> frames(participant, frame_topic, frame_qos);
  std::cout << "WATCHING" << std::endl;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  std::uint32_t deadline_total = 0;
  std::map<int, std::int64_t> last_frame_ns;  // by unit
  while (std::chrono::steady_clock::now() < end) {
    markers.WaitForData(std::chrono::milliseconds(1));
    for (const auto& s : markers.Take()) {
      if (!s.valid()) continue;
      std::string units;
      for (std::uint32_t i = 0; i < s.data.units_used._length; ++i) {
        units += (i ? "," : "") + std::to_string(s.data.units_used._buffer[i]);
      }
      std::cout << "MARKERS " << MonotonicNs() << " units=" << units
                << " n=" << s.data.markers._length << "\n";
    }
    for (const auto& f : frames.Take(256)) {
      if (f.valid()) last_frame_ns[f.data.unit_id] = MonotonicNs();
    }
    dds_requested_deadline_missed_status_t missed{};
    if (dds_get_requested_deadline_missed_status(frames.handle(), &missed) == DDS_RETCODE_OK &&
        missed.total_count > deadline_total) {
      deadline_total = missed.total_count;
      const std::int64_t now = MonotonicNs();
      lvt_CameraFrame key{};
      std::int64_t since = -1;
      if (dds_instance_get_key(frames.handle(), missed.last_instance_handle, &key) ==
              DDS_RETCODE_OK &&
          last_frame_ns.count(key.unit_id)) {
        since = now - last_frame_ns[key.unit_id];
      }
      std::cout << "DEADLINE " << now << " total=" << deadline_total << " unit=" << key.unit_id
                << " since_last_frame_ns=" << since << "\n";
    }
    std::cout.flush();
  }
  std::cout << "DONE" << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto eq = a.find('=');
    if (eq != std::string::npos) args[a.substr(0, eq)] = a.substr(eq + 1);
  }
  const int domain = std::stoi(args["domain"]);
  const double seconds = std::stod(args.count("seconds") ? args["seconds"] : "3");
  std::optional<lvt::dds::SecurityFiles> files;
  if (args.count("pki")) files = lvt::dds::IdentityFiles(args["pki"], args["identity"]);
  std::unique_ptr<lvt::dds::Participant> participant;
  try {
    participant = std::make_unique<lvt::dds::Participant>(domain, "", files ? &*files : nullptr);
  } catch (const std::exception& e) {
    std::cout << "REFUSED_PARTICIPANT " << e.what() << std::endl;
    return 3;
  }
  if (args.count("watch")) {
    return Watch(*participant, seconds, std::stod(args["frame_rate_hz"]));
  }
  std::vector<TopicProbe> probes;
  lvt::dds::ForEachTopicType([&]<typename T>() {
    if (auto probe = OpenProbe<T>(*participant)) probes.push_back(std::move(*probe));
  });
  std::unique_ptr<lvt::dds::Topic<lvt_MirrorCommand>> command_topic;
  std::unique_ptr<lvt::dds::Writer<lvt_MirrorCommand>> command_writer;
  const int command_unit = args.count("command_unit") ? std::stoi(args["command_unit"]) : 0;
  if (command_unit > 0) {
    try {
      command_topic = std::make_unique<lvt::dds::Topic<lvt_MirrorCommand>>(*participant);
      command_writer =
          std::make_unique<lvt::dds::Writer<lvt_MirrorCommand>>(*participant, *command_topic);
    } catch (const std::exception&) {
      std::cout << "REFUSED_WRITER MirrorCommand" << std::endl;
    }
  }
  std::cout << "PROBING" << std::endl;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int written = 0;
  dds_instance_handle_t own = 0;
  if (command_writer) dds_get_instance_handle(command_writer->handle(), &own);
  while (std::chrono::steady_clock::now() < end) {
    if (command_writer) {
      lvt_MirrorCommand command{};
      command.unit_id = command_unit;
      command.seq = static_cast<unsigned long long>(written + 1);
      command.t_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
      command.mode = lvt_MIRROR_HOLD;
      (void)lvt::dds::SetString(command.issuer, "probe");
      if (command_writer->Write(command).ok()) ++written;
    }
    for (TopicProbe& probe : probes) probe.received += probe.take_valid(own);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (command_unit > 0) std::cout << "COMMANDS_WRITTEN " << written << std::endl;
  for (const TopicProbe& probe : probes) {
    std::cout << "RECEIVED " << probe.name << " " << probe.received << std::endl;
  }
  std::cout << "DONE" << std::endl;
  return 0;
}
