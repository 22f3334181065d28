// lvt-recorder on DDS (docs/recording.md): one lossless raw reader per recorded topic
// (reliable, KEEP_ALL, TRANSIENT_LOCAL where the topic's profile is durable), whose CDR bytes
// go unchanged into the RecordingSink. The DDS side never waits on the disk, so a slow disk
// shows as queue depth and, past the bound, as counted drops, never as a stalled reader that
// makes the writers' histories overflow unseen.
#pragma once

#include <prometheus/counter.h>
#include <prometheus/gauge.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dds/entities.h"
#include "recorder_options.h"
#include "recording_sink.h"
#include "runtime/service.h"
#include "sequence_gaps.h"

namespace lvt::recorder {

// What a recording session ended with (also the summary JSON, docs/recording.md).
struct TopicSummary {
  std::string topic;
  std::uint64_t messages = 0;
  std::uint64_t bytes = 0;
  std::uint64_t sample_lost = 0;      // DDS SAMPLE_LOST: never reached the reader
  std::uint64_t sample_rejected = 0;  // DDS SAMPLE_REJECTED: refused by resource limits
  std::uint64_t dropped = 0;          // taken but not written (queue full, write error)
  // Missing by the topic's own counter (sequence_gaps.h): lost on the wire without a
  // SAMPLE_LOST, or never written.
  std::uint64_t sequence_gaps = 0;
  std::uint64_t lost() const { return sample_lost + sample_rejected + dropped + sequence_gaps; }
};

struct RecordingSummary {
  std::vector<std::filesystem::path> files;
  std::vector<TopicSummary> topics;
  double duration_s = 0;
  std::uint64_t file_bytes = 0;
  std::string error;  // first write error, "" if none
  std::uint64_t messages() const;
  std::uint64_t lost() const;
  bool ok() const { return error.empty() && lost() == 0; }
};

class Recorder {
 public:
  Recorder(runtime::ServiceContext& ctx, RecorderOptions options);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Opens the first file. "" or what went wrong.
  std::string Start();
  // One pass: waits up to `timeout` for data, takes every sample, queues it for the disk.
  void Step(std::chrono::nanoseconds timeout);
  // Takes what is still in the readers, writes everything and closes the file.
  RecordingSummary Finish();
  // The summary so far (progress line, metrics).
  RecordingSummary Summary() const;

  // One recorded topic: its DDS reader and its metrics (recorder.cpp).
  struct Channel;

 private:
  void OpenReaders();
  void TakeAll();
  void Take(const std::vector<std::size_t>& channels);
  static constexpr std::chrono::milliseconds kBatchingPause{4};
  std::vector<std::uint64_t> LostPerChannel() const;
  void ExportMetrics();

  runtime::ServiceContext& ctx_;
  RecorderOptions options_;
  std::vector<std::unique_ptr<Channel>> channels_;
  std::unique_ptr<RecordingSink> sink_;
  std::unique_ptr<dds::WaitSet> waitset_;
  std::chrono::steady_clock::time_point started_;
  std::vector<dds::RawSample> taken_;  // reused between takes

  prometheus::Gauge* queued_bytes_ = nullptr;
  prometheus::Gauge* file_bytes_ = nullptr;
  prometheus::Gauge* files_ = nullptr;
};

// Writes the summary as JSON (docs/recording.md "Summary"). "" or what went wrong.
std::string WriteSummaryJson(const RecordingSummary& summary, const std::filesystem::path& path);
// The summary file of a recording: <output stem>.summary.json beside it.
std::filesystem::path SummaryPath(const RecorderOptions& options);

}  // namespace lvt::recorder
