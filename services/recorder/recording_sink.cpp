#include "recording_sink.h"

#include <cstring>
#include <span>
#include <system_error>

namespace lvt::recorder {
namespace {

std::uint64_t Unsigned(std::int64_t t_ns) {
  return t_ns < 0 ? 0 : static_cast<std::uint64_t>(t_ns);
}

}  // namespace

RecordingSink::RecordingSink(RecorderOptions options,
                             std::vector<RecordedChannel> channels,
                             std::map<std::string, std::string> session,
                             std::string lab_config_text)
    : options_(std::move(options)),
      channels_(std::move(channels)),
      session_(std::move(session)),
      lab_config_text_(std::move(lab_config_text)),
      sequence_(channels_.size(), 0),
      messages_in_file_(channels_.size(), 0),
      lost_(channels_.size(), 0) {
  progress_.channels.resize(channels_.size());
}

RecordingSink::~RecordingSink() { Finish(lost_); }

std::filesystem::path RecordingSink::FilePath(int index) const {
  if (!options_.rotation()) return options_.output;
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "-%03d", index);
  std::filesystem::path path = options_.output;
  path.replace_filename(options_.output.stem().string() + suffix +
                        options_.output.extension().string());
  return path;
}

std::string RecordingSink::Start() {
  std::error_code ec;
  const std::filesystem::path folder = options_.output.parent_path();
  if (!folder.empty()) std::filesystem::create_directories(folder, ec);
  if (ec) return folder.string() + ": cannot create the recording folder: " + ec.message();
  if (!OpenFile()) return Progress().error;
  thread_ = std::thread([this] { Run(); });
  return {};
}

bool RecordingSink::OpenFile() {
  ++file_index_;
  const std::filesystem::path path = FilePath(file_index_);
  mcap::WriterOptions writer_options;
  writer_options.compression = options_.compression;
  writer_options.chunk_size_bytes = options_.chunk_size_bytes;
  mcap::StringMap session = session_;
  session["file_index"] = std::to_string(file_index_);
  mcap::Status status;
  writer_ = recording::RecordingWriter::Open(
      path, writer_options, channels_, session, lab_config_text_, &status);
  if (writer_ == nullptr) {
    FailWrite(status.message);
    return false;
  }
  std::fill(messages_in_file_.begin(), messages_in_file_.end(), 0);
  file_opened_ = last_flush_ = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  progress_.files.push_back(path);
  return true;
}

void RecordingSink::CloseFile() {
  if (writer_ == nullptr) return;
  mcap::StringMap totals;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 0; i < channels_.size(); ++i) {
      totals[channels_[i].topic + ".messages"] = std::to_string(messages_in_file_[i]);
      totals[channels_[i].topic + ".lost"] =
          std::to_string(lost_[i] + progress_.channels[i].dropped);
    }
  }
  const mcap::Status s = writer_->Close(std::move(totals));
  if (!s.ok) FailWrite(s.message);
  std::lock_guard<std::mutex> lock(mutex_);
  progress_.file_bytes += writer_->bytes_written();
  current_file_bytes_ = 0;
  writer_.reset();
}

void RecordingSink::FailWrite(const std::string& what) {
  failed_ = true;
  std::lock_guard<std::mutex> lock(mutex_);
  if (progress_.error.empty()) progress_.error = what;
}

void RecordingSink::Push(std::size_t channel,
                         std::int64_t log_time_ns,
                         std::int64_t publish_time_ns,
                         std::vector<std::uint8_t> cdr) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (channel >= channels_.size()) return;  // a caller's bug; never an index into the queue
  if (stop_ || queued_bytes_ + cdr.size() > options_.max_queue_bytes) {
    ++progress_.channels[channel].dropped;
    return;
  }
  queued_bytes_ += cdr.size();
  queue_.push_back(
      {static_cast<std::uint32_t>(channel), log_time_ns, publish_time_ns, std::move(cdr)});
  wake_.notify_one();
}

void RecordingSink::ReportLost(const std::vector<std::uint64_t>& lost_per_channel) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (std::size_t i = 0; i < lost_.size() && i < lost_per_channel.size(); ++i)
    lost_[i] = lost_per_channel[i];
}

void RecordingSink::Run() {
  std::vector<Pending> batch;
  for (;;) {
    bool stopping = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, options_.flush_interval, [this] { return stop_ || !queue_.empty(); });
      batch.swap(queue_);
      queued_bytes_ = 0;
      stopping = stop_;
    }
    WriteBatch(batch);
    batch.clear();
    const auto now = std::chrono::steady_clock::now();
    if (writer_ != nullptr && now - last_flush_ >= options_.flush_interval) {
      const mcap::Status s = writer_->Flush();
      if (!s.ok) FailWrite(s.message);
      last_flush_ = now;
    }
    if (stopping) break;
    const bool too_big = options_.rotate_bytes > 0 && writer_ != nullptr &&
                         writer_->bytes_written() >= options_.rotate_bytes;
    const bool too_old =
        options_.rotate_after.count() > 0 && now - file_opened_ >= options_.rotate_after;
    // The next file opens with the next message (WriteBatch), so a session never ends
    // with an empty file.
    if (writer_ != nullptr && (too_big || too_old)) CloseFile();
  }
  CloseFile();
}

void RecordingSink::WriteBatch(std::vector<Pending>& batch) {
  if (!batch.empty() && writer_ == nullptr && !failed_) OpenFile();
  std::vector<ChannelCounts> written(channels_.size());
  for (Pending& m : batch) {
    ChannelCounts& counts = written[m.channel];
    if (writer_ == nullptr) {
      ++counts.dropped;
      continue;
    }
    const mcap::Status s = writer_->Write(m.channel,
                                          sequence_[m.channel]++,
                                          Unsigned(m.log_time_ns),
                                          Unsigned(m.publish_time_ns),
                                          m.cdr);
    if (!s.ok) {
      // The file is unusable from here on (disk full, I/O error): stop writing into it and
      // count what follows as dropped rather than lose track of it.
      FailWrite(s.message);
      writer_.reset();
      ++counts.dropped;
      continue;
    }
    ++counts.messages;
    counts.bytes += m.cdr.size();
    ++messages_in_file_[m.channel];
  }
  std::lock_guard<std::mutex> lock(mutex_);
  current_file_bytes_ = writer_ != nullptr ? writer_->bytes_written() : 0;
  for (std::size_t i = 0; i < written.size(); ++i) {
    progress_.channels[i].messages += written[i].messages;
    progress_.channels[i].bytes += written[i].bytes;
    progress_.channels[i].dropped += written[i].dropped;
  }
}

std::string RecordingSink::Finish(const std::vector<std::uint64_t>& lost_per_channel) {
  ReportLost(lost_per_channel);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (finished_) return progress_.error;
    finished_ = true;
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) {
    thread_.join();
  } else {
    CloseFile();  // Start() failed or was never called
  }
  return Progress().error;
}

SinkProgress RecordingSink::Progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  SinkProgress p = progress_;
  p.queued_bytes = queued_bytes_;
  p.file_bytes += current_file_bytes_;
  return p;
}

}  // namespace lvt::recorder
