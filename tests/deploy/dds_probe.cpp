// lvt_dds_probe: a participant that tries to read every lab topic and, if asked, to command
// a mirror, for deploy/security (a secure lab seen from outside and from inside).
// Usage: lvt_dds_probe domain=D seconds=S [pki=DIR identity=NAME] [command_unit=U]
// Without pki= it is plain (no credentials). It prints, one per line:
//   REFUSED_TOPIC <topic> | REFUSED_READER <topic> | REFUSED_WRITER MirrorCommand
//   COMMANDS_WRITTEN <n>          (MIRROR_HOLD for command_unit, issuer "probe")
//   RECEIVED <topic> <samples>    for every topic it could read (from other participants)
//   DONE
// and dies with its parent (PR_SET_PDEATHSIG).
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
