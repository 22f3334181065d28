#include "recorder.h"

#include <prometheus/registry.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <type_traits>

#include "dds/topics.h"
#include "io/text_fields.h"
#include "recording/recording_writer.h"

namespace lvt::recorder {

struct Recorder::Channel {
  std::string topic;
  std::string type_name;
  std::shared_ptr<void> dds_topic;  // the typed dds::Topic<T>, kept alive for the reader
  std::shared_ptr<dds::ReaderBase> reader;
  prometheus::Counter* messages = nullptr;
  prometheus::Counter* bytes = nullptr;
  prometheus::Counter* lost[3] = {};  // sample_lost, sample_rejected, dropped
  std::uint64_t exported[5] = {};     // the values the counters above last saw
  std::optional<SequenceGaps> gaps;   // topics that carry a +1 counter per sample and key
  prometheus::Counter* gap_counter = nullptr;
  std::uint64_t gaps_exported = 0;
};

namespace {

// The counter each topic carries, where it is +1 per sample of one writer and key.
// CameraFrame.frame_seq is copied from CameraRaw, so a raw frame the gateway refused (bad
// input, counted by the gateway) also shows as a gap: the recording has no CameraFrame for
// that exposure, and says so (docs/recording.md).
template <typename T>
std::optional<SequenceGaps> CounterOf() {
  if constexpr (std::is_same_v<T, lvt_CameraRaw> || std::is_same_v<T, lvt_CameraFrame>) {
    return SequenceGaps::For(&T::unit_id, &T::frame_seq);
  } else if constexpr (std::is_same_v<T, lvt_EncoderSample> || std::is_same_v<T, lvt_MirrorState> ||
                       std::is_same_v<T, lvt_ServoCommand>) {
    return SequenceGaps::For(&T::unit_id, &T::seq);
  } else if constexpr (std::is_same_v<T, lvt_Markers3D> || std::is_same_v<T, lvt_GroundTruth>) {
    return SequenceGaps::ForKeyless(&T::seq);
  } else {
    return std::nullopt;
  }
}

template <typename T>
std::unique_ptr<Recorder::Channel> MakeChannel(runtime::ServiceContext& ctx) {
  auto c = std::make_unique<Recorder::Channel>();
  auto topic = std::make_shared<dds::Topic<T>>(ctx.participant());
  c->topic = topic->name();
  c->type_name = dds::TopicTraits<T>::Descriptor()->m_typename;
  // KEEP_ALL: nothing is replaced in the reader's history before it is taken. No deadline is
  // requested (the recorder judges no rate), so it matches every writer's offer.
  dds::QosOptions qos;
  qos.keep_all = true;
  c->reader = std::make_shared<dds::Reader<T>>(
      ctx.participant(), *topic, qos, ctx.DdsEvents(topic->name()));
  c->dds_topic = std::move(topic);
  c->gaps = CounterOf<T>();
  return c;
}

}  // namespace

std::uint64_t RecordingSummary::messages() const {
  std::uint64_t n = 0;
  for (const TopicSummary& t : topics) n += t.messages;
  return n;
}

std::uint64_t RecordingSummary::lost() const {
  std::uint64_t n = 0;
  for (const TopicSummary& t : topics) n += t.lost();
  return n;
}

Recorder::Recorder(runtime::ServiceContext& ctx, RecorderOptions options)
    : ctx_(ctx), options_(std::move(options)) {
  OpenReaders();
}

Recorder::~Recorder() {
  if (sink_ != nullptr) sink_->Finish(LostPerChannel());
}

void Recorder::OpenReaders() {
  const auto wanted = [&](const char* name) {
    return options_.topics.empty() ||
           std::find(options_.topics.begin(), options_.topics.end(), name) != options_.topics.end();
  };
  dds::ForEachTopicType([&]<typename T>() {
    if (wanted(dds::TopicTraits<T>::kName)) channels_.push_back(MakeChannel<T>(ctx_));
  });
  waitset_ = std::make_unique<dds::WaitSet>(ctx_.participant());
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const dds::Status s =
        waitset_->AttachDataAvailable(*channels_[i]->reader, static_cast<dds_attach_t>(i));
    if (!s.ok()) throw std::runtime_error(s.message());
  }

  prometheus::Registry& registry = ctx_.metrics();
  auto& messages = prometheus::BuildCounter()
                       .Name("lvt_recorder_messages_total")
                       .Help("samples written to the recording, per topic")
                       .Register(registry);
  auto& bytes = prometheus::BuildCounter()
                    .Name("lvt_recorder_bytes_total")
                    .Help("CDR bytes written to the recording (before compression), per topic")
                    .Register(registry);
  auto& lost = prometheus::BuildCounter()
                   .Name("lvt_recorder_lost_total")
                   .Help(
                       "samples the recording misses, per topic and reason (sample_lost, "
                       "sample_rejected: DDS statuses; dropped: queue full or write error)")
                   .Register(registry);
  auto& gaps = prometheus::BuildCounter()
                   .Name("lvt_recorder_sequence_gaps_total")
                   .Help(
                       "samples missing by the topic's own +1 counter (lost on the wire, which "
                       "Cyclone does not report, or never written), per topic")
                   .Register(registry);
  for (auto& c : channels_) {
    if (c->gaps) c->gap_counter = &gaps.Add({{"topic", c->topic}});
    c->messages = &messages.Add({{"topic", c->topic}});
    c->bytes = &bytes.Add({{"topic", c->topic}});
    c->lost[0] = &lost.Add({{"topic", c->topic}, {"reason", "sample_lost"}});
    c->lost[1] = &lost.Add({{"topic", c->topic}, {"reason", "sample_rejected"}});
    c->lost[2] = &lost.Add({{"topic", c->topic}, {"reason", "dropped"}});
  }
  auto gauge = [&](const char* name, const char* help) {
    return &prometheus::BuildGauge().Name(name).Help(help).Register(registry).Add({});
  };
  queued_bytes_ = gauge("lvt_recorder_queue_bytes", "bytes taken from DDS, not yet on disk");
  file_bytes_ = gauge("lvt_recorder_file_bytes", "bytes written to the recording's files");
  files_ = gauge("lvt_recorder_files", "files of this recording so far (rotation)");
}

std::string Recorder::Start() {
  std::vector<RecordedChannel> recorded;
  for (const auto& c : channels_) {
    std::optional<recording::ChannelSpec> spec = recording::ChannelForTopic(c->topic);
    if (!spec || spec->schema_text.empty())
      return "no embedded IDL defines " + c->type_name + " (a build defect)";
    recorded.push_back(std::move(*spec));
  }
  const runtime::ServiceStatusReport status = ctx_.CurrentStatus();
  std::map<std::string, std::string> session = {
      {"lab", ctx_.lab().name},
      {"lab_config", ctx_.lab().path.string()},
      {"config_hash", ctx_.lab().hash},
      {"software_version", status.version},
      {"host", status.host},
      {"recorder_pid", std::to_string(status.pid)},
      {"t_started_ns", std::to_string(runtime::LabClockNs())},
      {"dds_domain", std::to_string(ctx_.dds_domain())},
  };
  // The lab config goes into every file (kLabConfigMetadata) for the offline tools; a file
  // that cannot be read now is recorded without it, and said.
  std::string lab_text;
  if (const io::IoStatus read = io::ReadWholeFile(ctx_.lab().path, lab_text); !read.ok)
    ctx_.log().warn("{}: the recording will hold no lab config", read.ToString());
  sink_ =
      std::make_unique<RecordingSink>(options_, std::move(recorded), std::move(session), lab_text);
  started_ = std::chrono::steady_clock::now();
  return sink_->Start();
}

void Recorder::Step(std::chrono::nanoseconds timeout) {
  const std::vector<dds_attach_t> fired = waitset_->Wait(timeout);
  std::vector<std::size_t> ready;
  for (dds_attach_t token : fired)
    if (token >= 0 && static_cast<std::size_t>(token) < channels_.size())
      ready.push_back(static_cast<std::size_t>(token));
  Take(ready);
  // The recorder needs no low latency: letting samples gather for a few milliseconds turns
  // thousands of wake-ups and takes per second into hundreds. Safe against loss, since the
  // readers keep everything (KEEP_ALL) and kBatchingPause is far below what fills a writer's
  // KEEP_LAST history (32 samples: 32 ms at 1 kHz per instance).
  std::this_thread::sleep_for(kBatchingPause);
  ExportMetrics();
  ctx_.Heartbeat();
}

void Recorder::TakeAll() {
  std::vector<std::size_t> all(channels_.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  Take(all);
}

void Recorder::Take(const std::vector<std::size_t>& channels) {
  constexpr int32_t kBatch = 256;
  for (std::size_t i : channels) {
    // Everything in the reader now. A take returns samples grouped by instance (key), not in
    // the order they were written, so the whole backlog is taken before ordering it: what a
    // writer sent arrives in order, so the backlog holds a prefix of each writer's samples,
    // and sorting it by source timestamp (stable: equal stamps keep their order) restores
    // the order of writing, which replay follows.
    taken_.clear();
    for (;;) {
      const std::size_t before = taken_.size();
      const dds::Status s = channels_[i]->reader->TakeRaw(taken_, kBatch);
      if (!s.ok()) {
        ctx_.log().warn("{}", s.message());
        break;
      }
      if (taken_.size() - before < static_cast<std::size_t>(kBatch)) break;
    }
    // Reception time, one reading per take: the backlog was in the reader's cache together.
    const std::int64_t log_time_ns = runtime::LabClockNs();
    std::stable_sort(taken_.begin(), taken_.end(), [](const auto& a, const auto& b) {
      return a.info.source_timestamp < b.info.source_timestamp;
    });
    for (dds::RawSample& sample : taken_) {
      if (!sample.valid()) continue;  // an instance state change (dispose, writer gone)
      if (channels_[i]->gaps) channels_[i]->gaps->Observe(sample.cdr);
      sink_->Push(i, log_time_ns, sample.info.source_timestamp, std::move(sample.cdr));
    }
  }
}

std::vector<std::uint64_t> Recorder::LostPerChannel() const {
  std::vector<std::uint64_t> lost;
  for (const auto& c : channels_) {
    const dds::EventCounters& counters = c->reader->counters();
    lost.push_back(counters.sample_lost.load() + counters.sample_rejected.load() +
                   (c->gaps ? c->gaps->gaps() : 0));
  }
  return lost;
}

void Recorder::ExportMetrics() {
  const SinkProgress p = sink_->Progress();
  sink_->ReportLost(LostPerChannel());
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    Channel& c = *channels_[i];
    const dds::EventCounters& counters = c.reader->counters();
    const std::uint64_t now[5] = {p.channels[i].messages,
                                  p.channels[i].bytes,
                                  counters.sample_lost.load(),
                                  counters.sample_rejected.load(),
                                  p.channels[i].dropped};
    prometheus::Counter* targets[5] = {c.messages, c.bytes, c.lost[0], c.lost[1], c.lost[2]};
    for (int k = 0; k < 5; ++k) {
      if (now[k] > c.exported[k])
        targets[k]->Increment(static_cast<double>(now[k] - c.exported[k]));
      c.exported[k] = now[k];
    }
  }
  for (auto& c : channels_) {
    if (!c->gaps || c->gaps->gaps() == c->gaps_exported) continue;
    c->gap_counter->Increment(static_cast<double>(c->gaps->gaps() - c->gaps_exported));
    c->gaps_exported = c->gaps->gaps();
  }
  queued_bytes_->Set(static_cast<double>(p.queued_bytes));
  file_bytes_->Set(static_cast<double>(p.file_bytes));
  files_->Set(static_cast<double>(p.files.size()));
}

RecordingSummary Recorder::Summary() const {
  RecordingSummary summary;
  if (sink_ == nullptr) return summary;
  const SinkProgress p = sink_->Progress();
  summary.files = p.files;
  summary.file_bytes = p.file_bytes;
  summary.error = p.error;
  summary.duration_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const dds::EventCounters& counters = channels_[i]->reader->counters();
    summary.topics.push_back({channels_[i]->topic,
                              p.channels[i].messages,
                              p.channels[i].bytes,
                              counters.sample_lost.load(),
                              counters.sample_rejected.load(),
                              p.channels[i].dropped,
                              channels_[i]->gaps ? channels_[i]->gaps->gaps() : 0});
  }
  return summary;
}

RecordingSummary Recorder::Finish() {
  if (sink_ == nullptr) return {};
  TakeAll();
  sink_->Finish(LostPerChannel());
  ExportMetrics();
  return Summary();
}

std::filesystem::path SummaryPath(const RecorderOptions& options) {
  std::filesystem::path path = options.output;
  path.replace_filename(options.output.stem().string() + ".summary.json");
  return path;
}

std::string WriteSummaryJson(const RecordingSummary& summary, const std::filesystem::path& path) {
  nlohmann::ordered_json j;
  j["ok"] = summary.ok();
  j["files"] = nlohmann::json::array();
  for (const auto& f : summary.files) j["files"].push_back(f.string());
  j["duration_s"] = summary.duration_s;
  j["messages"] = summary.messages();
  j["lost"] = summary.lost();
  j["file_bytes"] = summary.file_bytes;
  if (summary.duration_s > 0) {
    j["messages_per_s"] = static_cast<double>(summary.messages()) / summary.duration_s;
    j["file_mb_per_s"] = static_cast<double>(summary.file_bytes) / 1e6 / summary.duration_s;
  }
  if (!summary.error.empty()) j["error"] = summary.error;
  nlohmann::ordered_json topics = nlohmann::ordered_json::object();
  for (const TopicSummary& t : summary.topics) {
    topics[t.topic] = {{"messages", t.messages},
                       {"bytes", t.bytes},
                       {"lost", t.lost()},
                       {"sample_lost", t.sample_lost},
                       {"sample_rejected", t.sample_rejected},
                       {"dropped", t.dropped},
                       {"sequence_gaps", t.sequence_gaps}};
  }
  j["topics"] = topics;
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) return path.string() + ": cannot write the recording summary";
  return {};
}

}  // namespace lvt::recorder
