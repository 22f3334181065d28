// `lvt replay FILE (--config LAB.toml | --domain N) [--rate X | --max] [--topics A,B]`:
// republishes a recording's samples on DDS with their recorded timing (scaled by --rate), or
// as fast as the readers acknowledge them (--max), so services under test see what the lab
// saw (docs/recording.md "Replaying a recording").
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include "command_registry.h"
#include "config/lab_config.h"
#include "dds/cdr.h"
#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/topics.h"
#include "lab_participant.h"
#include "recording/recording_file.h"
#include "recording/recording_writer.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct ReplayOptions {
  std::string file;
  std::string config;
  std::optional<int> domain;
  double rate = 1.0;
  bool max = false;
  std::string topics;
  double wait_s = 5.0;
};

// One replayed topic: a typed writer fed with decoded recorded samples (Cyclone 0.10 cannot
// write raw CDR through a typed writer; decoding and writing gives the same wire bytes).
struct TopicWriter {
  std::string name;
  std::shared_ptr<void> keep_alive;  // the dds::Topic<T>, writer and decoded sample
  const lvt::dds::WriterBase* writer = nullptr;
  std::function<lvt::dds::Status(std::span<const std::uint8_t>)> write;
  std::uint64_t written = 0;
  std::uint64_t refused = 0;
};

// Readers of sensor streams request a deadline, and a writer offering none does not match
// them. A deadline of 1.5 periods of the topic's recorded rate over all its keys is shorter
// than any reader's per-key request, so it matches every reader.
lvt::dds::QosOptions OfferedQos(lvt::dds::QosProfile profile, double recorded_rate_hz) {
  lvt::dds::QosOptions q;
  if (profile == lvt::dds::QosProfile::kSensorStream)
    q.rate_hz = recorded_rate_hz > 0 ? recorded_rate_hz : 1000.0;
  return q;
}

// Messages per second of a channel over the whole recording (0 without a Statistics record).
double RecordedRate(const lvt::recording::RecordingFile& file, const std::string& topic) {
  const auto& stats = file.container().statistics();
  const lvt::recording::RecordedTopic* t = file.FindTopic(topic);
  if (!stats || t == nullptr || stats->message_end_time_ns <= stats->message_start_time_ns)
    return 0;
  return static_cast<double>(t->messages) * 1e9 /
         static_cast<double>(stats->message_end_time_ns - stats->message_start_time_ns);
}

template <typename T>
TopicWriter MakeWriter(const lvt::dds::Participant& participant, double recorded_rate_hz) {
  struct Parts {
    Parts(const lvt::dds::Participant& p, const lvt::dds::QosOptions& qos)
        : topic(p), writer(p, topic, qos) {}
    lvt::dds::Topic<T> topic;
    lvt::dds::Writer<T> writer;
    lvt::dds::DecodedSample<T> sample;
  };
  auto parts = std::make_shared<Parts>(
      participant, OfferedQos(lvt::dds::TopicTraits<T>::kProfile, recorded_rate_hz));
  TopicWriter w;
  w.name = lvt::dds::TopicTraits<T>::kName;
  w.writer = &parts->writer;
  w.write = [p = parts.get()](std::span<const std::uint8_t> cdr) {
    const lvt::dds::Status s = p->sample.Decode(cdr);
    return s.ok() ? p->writer.Write(p->sample.get()) : s;
  };
  w.keep_alive = std::move(parts);
  return w;
}

int RunReplay(const ReplayOptions& o) {
  std::string error;
  const auto file = lvt::recording::RecordingFile::Open(o.file, &error);
  if (file == nullptr) {
    std::cerr << "lvt replay: " << error << "\n";
    return 2;
  }
  int domain = o.domain.value_or(-1);
  std::string profile;
  if (!o.config.empty()) {
    const lvt::config::ConfigResult lab = lvt::config::LoadLabConfig(o.config);
    if (!lab.usable()) {
      std::cerr << lab.ErrorText() << "\nlvt replay: fix the lab config\n";
      return 2;
    }
    if (lab.config->security.secure) {
      // Replay writes sensor topics that only the lab's own services may write there.
      std::cerr << "lvt replay: " << o.config
                << " is a secure lab; no identity may replay sensor topics into its domain. "
                   "Replay with a plain lab file or --domain N on a domain of its own\n";
      return 2;
    }
    if (!o.domain) domain = lab.config->dds_domain;
    profile = lvt::cli::LabProfileUri(*lab.config);
  }
  if (domain < 0) {
    std::cerr << "lvt replay: say where to publish: --config LAB.toml or --domain N\n";
    return 2;
  }
  // Default: every topic of the recording but ServiceStatus (the recorded services' states
  // would misinform `lvt status` about the services running now).
  const std::vector<std::string> topic_list = lvt::recording::SplitTopicList(o.topics);
  const std::set<std::string> asked(topic_list.begin(), topic_list.end());
  for (const std::string& t : asked) {
    const lvt::recording::RecordedTopic* rt = file->FindTopic(t);
    if (rt == nullptr || !rt->usable()) {
      std::cerr << "lvt replay: " << o.file << ": "
                << (rt == nullptr ? "no channel " + t : t + ": " + rt->unusable_because) << "\n";
      return 2;
    }
  }
  lvt::dds::Participant participant(domain, profile);
  std::map<std::string, TopicWriter> writers;
  lvt::dds::ForEachTopicType([&]<typename T>() {
    const std::string name = lvt::dds::TopicTraits<T>::kName;
    const lvt::recording::RecordedTopic* rt = file->FindTopic(name);
    const bool wanted = asked.empty() ? name != "ServiceStatus" : asked.count(name) > 0;
    if (wanted && rt != nullptr && rt->usable())
      writers.emplace(name, MakeWriter<T>(participant, RecordedRate(*file, name)));
  });
  if (writers.empty()) {
    std::cerr << "lvt replay: " << o.file << ": nothing to replay (`lvt record info` lists it)\n";
    return 2;
  }
  // Readers first: what is written before they match is gone for them.
  const auto wait_until = Clock::now() + std::chrono::duration<double>(o.wait_s);
  for (auto& [name, w] : writers) {
    while (w.writer->matched_readers() == 0 && Clock::now() < wait_until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (w.writer->matched_readers() == 0)
      std::cerr << "lvt replay: no reader of " << name << " on domain " << domain << "\n";
  }
  std::cerr << "lvt replay: " << o.file << " -> domain " << domain << ", "
            << (o.max ? std::string("as fast as acknowledged") : "rate x" + std::to_string(o.rate))
            << "\n";
  std::vector<std::string> topics;
  for (const auto& [name, w] : writers) topics.push_back(name);
  std::optional<std::uint64_t> first_ns;
  const Clock::time_point start = Clock::now();
  auto next_progress = start + std::chrono::seconds(2);
  std::uint64_t total = 0;
  const lvt::mcap::Status s = file->ForEach(
      topics, [&](const lvt::recording::RecordedTopic& t, const lvt::mcap::MessageView& m) {
        // Paced by the publish time (the writer's clock at its write, exact) rather than the
        // log time (the recorder's reception, shared by all it took together), so the
        // services see the lab's own spacing of samples, not the recorder's batching.
        const std::uint64_t t_ns = m.publish_time_ns != 0 ? m.publish_time_ns : m.log_time_ns;
        if (!first_ns) first_ns = t_ns;
        TopicWriter& w = writers.at(t.topic);
        if (!o.max) {
          const double offset_s =
              static_cast<double>(static_cast<std::int64_t>(t_ns - *first_ns)) * 1e-9;
          std::this_thread::sleep_until(start +
                                        std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(offset_s / o.rate)));
        }
        if (w.write(m.data).ok()) {
          ++w.written;
        } else {
          ++w.refused;  // a recorded sample this build refuses: counted, the rest goes on
        }
        if (o.max) (void)w.writer->WaitForAcks(std::chrono::seconds(10));
        ++total;
        if (Clock::now() >= next_progress) {
          std::cerr << "lvt replay: " << total << " messages\n";
          next_progress += std::chrono::seconds(2);
        }
        return true;
      });
  for (auto& [name, w] : writers) (void)w.writer->WaitForAcks(std::chrono::seconds(10));
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::cout << "lvt replay: " << total << " messages in " << elapsed << " s\n";
  int refused = 0;
  for (const auto& [name, w] : writers) {
    std::cout << "  " << name << ": " << w.written << " written";
    if (w.refused > 0) std::cout << ", " << w.refused << " refused";
    std::cout << "\n";
    refused += w.refused > 0;
  }
  if (!s.ok) std::cerr << "lvt replay: " << s.message << "\n";
  return s.ok && refused == 0 ? 0 : 1;
}

}  // namespace

LVT_REGISTER_COMMAND(replay, [](CLI::App& app) {
  app.description("republish a recording's samples on DDS with their recorded timing");
  auto o = std::make_shared<ReplayOptions>();
  app.add_option("FILE", o->file, "recording (.mcap)")->required();
  app.add_option("--config", o->config, "lab config: its DDS domain and profile");
  app.add_option("--domain", o->domain, "DDS domain (overrides the lab config's)");
  app.add_option("--rate", o->rate, "speed factor of the recorded timing")
      ->check(CLI::Range(0.01, 100.0));
  app.add_flag("--max", o->max, "as fast as the readers acknowledge, no timing");
  app.add_option("--topics", o->topics, "comma-separated topics (default: all but ServiceStatus)");
  app.add_option("--wait", o->wait_s, "seconds to wait for readers before starting")
      ->check(CLI::Range(0.0, 600.0));
  return [=] { return RunReplay(*o); };
});
