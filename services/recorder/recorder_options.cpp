#include "recorder_options.h"

#include <algorithm>
#include <ctime>

#include "dds/topics.h"
#include "recording/recording_writer.h"

namespace lvt::recorder {
namespace {

std::string Joined(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& name : names) list += (list.empty() ? "" : ", ") + name;
  return list;
}

std::string UtcStamp(std::chrono::system_clock::time_point t) {
  const std::time_t seconds = std::chrono::system_clock::to_time_t(t);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y%m%dT%H%M%SZ", &utc);
  return text;
}

}  // namespace

const std::vector<std::string>& RecordableTopicNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> all;
    dds::ForEachTopicType([&]<typename T>() { all.emplace_back(dds::TopicTraits<T>::kName); });
    return all;
  }();
  return names;
}

RecorderOptions LoadRecorderOptions(const config::LabConfig& lab,
                                    std::vector<config::ConfigError>& errors,
                                    std::chrono::system_clock::time_point now_utc) {
  RecorderOptions o;
  config::ServiceKeys keys(lab, "recorder");
  const std::string folder = keys.String("folder", "recordings");
  const std::string file = keys.String("file", "");
  const std::string stem =
      (lab.name.empty() ? std::string("lvt") : lab.name) + "-" + UtcStamp(now_utc);
  o.output = file.empty() ? lab.Resolve(folder) / (stem + ".mcap") : lab.Resolve(file);

  const std::string topics = keys.String("topics", "all");
  if (topics != "all") {
    for (const std::string& name : recording::SplitTopicList(topics)) {
      const auto& known = RecordableTopicNames();
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        keys.Error(
            "topics",
            "unknown topic \"" + name + "\" (say all, or list some of: " + Joined(known) + ")");
      } else {
        o.topics.push_back(name);
      }
    }
    if (o.topics.empty()) keys.Error("topics", "no topic to record: say \"all\" or list topics");
  }
  const std::string compression = keys.OneOf("compression", "zstd", {"zstd", "lz4", "none"});
  o.compression = *mcap::ParseCompression(compression);
  o.chunk_size_bytes = static_cast<std::uint64_t>(keys.Int("chunk_kb", 1024, 1, 1 << 20)) << 10;
  o.flush_interval = std::chrono::milliseconds(keys.Int("flush_interval_ms", 500, 10, 600'000));
  o.rotate_bytes = static_cast<std::uint64_t>(keys.Int("rotate_mb", 0, 0, 1 << 20)) << 20;
  o.rotate_after = std::chrono::seconds(keys.Int("rotate_s", 0, 0, 7 * 24 * 3600));
  o.max_queue_bytes = static_cast<std::uint64_t>(keys.Int("max_queue_mb", 256, 1, 1 << 16)) << 20;
  keys.RejectUnknownKeys();
  errors.insert(errors.end(), keys.errors().begin(), keys.errors().end());
  return o;
}

std::vector<config::ConfigError> CheckRecorderConfig(const config::LabConfig& lab) {
  std::vector<config::ConfigError> errors;
  (void)LoadRecorderOptions(lab, errors, std::chrono::system_clock::now());
  return errors;
}

}  // namespace lvt::recorder
