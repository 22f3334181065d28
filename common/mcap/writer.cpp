#include "mcap/writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <limits>
#include <system_error>
#include <utility>

#include "mcap/record_codec.h"

namespace lvt::mcap {
namespace {

constexpr std::size_t kMaxIdCount = std::numeric_limits<std::uint16_t>::max();
// write(2) may refuse counts above SSIZE_MAX and Linux writes at most ~2 GiB per call.
constexpr std::size_t kMaxWriteBytes = std::size_t{1} << 30;
// Preallocation of the chunk buffer: the chunk size plus room for the message that closes it,
// but not gigabytes for a caller who asks for huge chunks.
constexpr std::uint64_t kMaxChunkReserveBytes = std::uint64_t{64} << 20;

bool IndexEntryLess(const MessageIndexEntry& a, const MessageIndexEntry& b) {
  return a.log_time_ns != b.log_time_ns ? a.log_time_ns < b.log_time_ns : a.offset < b.offset;
}

}  // namespace

std::unique_ptr<Writer> Writer::Open(const std::filesystem::path& path,
                                     WriterOptions options,
                                     Status* status) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    *status =
        Status::Error(path.string() + ": cannot create: " + std::generic_category().message(errno));
    return nullptr;
  }
  std::unique_ptr<Writer> writer(new Writer(path, std::move(options), fd));
  std::vector<std::uint8_t> start(kMagic.begin(), kMagic.end());
  AppendRecord(Header{writer->options_.profile, writer->options_.library}, &start);
  *status = writer->WriteBytes(start);
  if (!status->ok) return nullptr;  // the destructor closes fd without writing more
  return writer;
}

Writer::Writer(std::filesystem::path path, WriterOptions options, int fd)
    : path_(std::move(path)),
      options_(std::move(options)),
      fd_(fd),
      compressor_(options_.zstd_level) {
  chunk_records_.reserve(static_cast<std::size_t>(
      std::min(options_.chunk_size_bytes + 64 * 1024, kMaxChunkReserveBytes)));
}

Writer::~Writer() {
  if (!closed_ && io_status_.ok) {
    (void)Close();
  } else if (fd_ >= 0) {
    ::close(fd_);
  }
}

Status Writer::IoError(const char* what, int error_number) {
  io_status_ = Status::Error(path_.string() + ": " + what + ": " +
                             std::generic_category().message(error_number));
  return io_status_;
}

Status Writer::Invalid(std::string what) const {
  return Status::Error(path_.string() + ": " + std::move(what));
}

Status Writer::Refuse(std::string what) {
  last_error_ = Invalid(std::move(what));
  return last_error_;
}

Status Writer::Usable() const {
  if (!io_status_.ok) return io_status_;
  if (closed_) return Status::Error(path_.string() + ": the writer is closed");
  return Status::Ok();
}

Status Writer::WriteBytes(std::span<const std::uint8_t> bytes) {
  const std::uint8_t* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, std::min(left, kMaxWriteBytes));
    if (n < 0) {
      if (errno == EINTR) continue;
      return IoError("write failed", errno);
    }
    if (n == 0) return IoError("write failed", EIO);
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  data_crc_.Update(bytes);
  bytes_written_ += bytes.size();
  return Status::Ok();
}

std::uint16_t Writer::AddSchema(std::string name,
                                std::string encoding,
                                std::span<const std::uint8_t> data) {
  if (Status usable = Usable(); !usable.ok) {
    last_error_ = usable;
    return 0;
  }
  if (schemas_.size() >= kMaxIdCount) {
    (void)Refuse("too many schemas (65535)");
    return 0;
  }
  Schema schema;
  schema.id = static_cast<std::uint16_t>(schemas_.size() + 1);
  schema.name = std::move(name);
  schema.encoding = std::move(encoding);
  schema.data.assign(data.begin(), data.end());
  scratch_.clear();
  AppendRecord(schema, &scratch_);
  if (!WriteBytes(scratch_).ok) return 0;
  schemas_.push_back(std::move(schema));
  last_error_ = Status::Ok();
  return schemas_.back().id;
}

std::uint16_t Writer::AddChannel(std::uint16_t schema_id,
                                 std::string topic,
                                 std::string message_encoding,
                                 StringMap metadata) {
  if (Status usable = Usable(); !usable.ok) {
    last_error_ = usable;
    return 0;
  }
  if (schema_id > schemas_.size()) {
    (void)Refuse("channel " + topic + " refers to unknown schema " + std::to_string(schema_id));
    return 0;
  }
  if (channels_.size() >= kMaxIdCount) {
    (void)Refuse("too many channels (65535)");
    return 0;
  }
  Channel channel;
  channel.id = static_cast<std::uint16_t>(channels_.size() + 1);
  channel.schema_id = schema_id;
  channel.topic = std::move(topic);
  channel.message_encoding = std::move(message_encoding);
  channel.metadata = std::move(metadata);
  scratch_.clear();
  AppendRecord(channel, &scratch_);
  if (!WriteBytes(scratch_).ok) return 0;
  channels_.push_back(std::move(channel));
  channel_states_.emplace_back();
  last_error_ = Status::Ok();
  return channels_.back().id;
}

Status Writer::WriteMessage(std::uint16_t channel_id,
                            std::uint32_t sequence,
                            std::uint64_t log_time_ns,
                            std::uint64_t publish_time_ns,
                            std::span<const std::uint8_t> data) {
  if (Status usable = Usable(); !usable.ok) return usable;
  if (channel_id == 0 || channel_id > channel_states_.size()) {
    return Invalid("message on unknown channel " + std::to_string(channel_id));
  }
  const std::uint64_t record_bytes = kRecordPrefixBytes + kMessageFixedBytes + data.size();
  if (record_bytes > kMaxChunkUncompressedBytes) {
    return Invalid("message of " + std::to_string(data.size()) +
                   " bytes does not fit in a chunk (1 GiB at most)");
  }
  if (chunk_message_count_ > 0 &&
      chunk_records_.size() + record_bytes > kMaxChunkUncompressedBytes) {
    if (Status closed = CloseChunk(); !closed.ok) return closed;
  }
  ChannelState& state = channel_states_[channel_id - 1];
  const std::uint64_t offset = chunk_records_.size();
  AppendMessageRecord(MessageView{channel_id, sequence, log_time_ns, publish_time_ns, data},
                      &chunk_records_);
  if (state.chunk_index.empty()) chunk_channels_.push_back(channel_id);
  state.chunk_index.push_back(MessageIndexEntry{log_time_ns, offset});
  ++state.message_count;
  if (chunk_message_count_ == 0) {
    chunk_start_time_ns_ = chunk_end_time_ns_ = log_time_ns;
  } else {
    chunk_start_time_ns_ = std::min(chunk_start_time_ns_, log_time_ns);
    chunk_end_time_ns_ = std::max(chunk_end_time_ns_, log_time_ns);
  }
  if (message_count_ == 0) {
    message_start_time_ns_ = message_end_time_ns_ = log_time_ns;
  } else {
    message_start_time_ns_ = std::min(message_start_time_ns_, log_time_ns);
    message_end_time_ns_ = std::max(message_end_time_ns_, log_time_ns);
  }
  ++chunk_message_count_;
  ++message_count_;
  if (chunk_records_.size() >= options_.chunk_size_bytes) return CloseChunk();
  return Status::Ok();
}

Status Writer::WriteMetadata(std::string name, StringMap metadata) {
  if (Status usable = Usable(); !usable.ok) return usable;
  MetadataIndex index;
  index.offset = bytes_written_;
  index.name = name;
  scratch_.clear();
  AppendRecord(Metadata{std::move(name), std::move(metadata)}, &scratch_);
  index.length = scratch_.size();
  if (Status written = WriteBytes(scratch_); !written.ok) return written;
  metadata_indexes_.push_back(std::move(index));
  ++metadata_count_;
  return Status::Ok();
}

Status Writer::Flush() {
  if (Status usable = Usable(); !usable.ok) return usable;
  return CloseChunk();
}

std::uint64_t Writer::channel_message_count(std::uint16_t channel_id) const {
  if (channel_id == 0 || channel_id > channel_states_.size()) return 0;
  return channel_states_[channel_id - 1].message_count;
}

Status Writer::CloseChunk() {
  if (chunk_message_count_ == 0) return Status::Ok();
  Chunk chunk;
  chunk.message_start_time_ns = chunk_start_time_ns_;
  chunk.message_end_time_ns = chunk_end_time_ns_;
  chunk.uncompressed_size = chunk_records_.size();
  chunk.uncompressed_crc = Crc32Of(chunk_records_);
  chunk.compression = std::string(CompressionName(options_.compression));
  std::span<const std::uint8_t> payload = chunk_records_;
  if (options_.compression != Compression::kNone) {
    const std::string error =
        compressor_.Compress(options_.compression, chunk_records_, &compressed_);
    if (!error.empty()) {
      io_status_ = Status::Error(path_.string() + ": chunk compression failed: " + error);
      return io_status_;
    }
    payload = compressed_;
  }
  ChunkIndex index;
  index.message_start_time_ns = chunk.message_start_time_ns;
  index.message_end_time_ns = chunk.message_end_time_ns;
  index.chunk_start_offset = bytes_written_;
  index.compression = chunk.compression;
  index.compressed_size = payload.size();
  index.uncompressed_size = chunk.uncompressed_size;
  scratch_.clear();
  AppendChunkPrefix(chunk, payload.size(), &scratch_);
  index.chunk_length = scratch_.size() + payload.size();
  if (Status s = WriteBytes(scratch_); !s.ok) return s;
  if (Status s = WriteBytes(payload); !s.ok) return s;
  if (Status s = WriteMessageIndexes(&index); !s.ok) return s;
  chunk_indexes_.push_back(std::move(index));

  chunk_records_.clear();
  chunk_channels_.clear();
  chunk_message_count_ = 0;
  // One huge message must not pin its buffer for the rest of the recording.
  if (chunk_records_.capacity() > 2 * kMaxChunkReserveBytes) chunk_records_.shrink_to_fit();
  if (compressed_.capacity() > 2 * kMaxChunkReserveBytes) compressed_.shrink_to_fit();
  return Status::Ok();
}

// Spec "Message Index": one record per channel with messages in the chunk, right after it.
// Channels in id order so the file does not depend on arrival order; entries by log time.
Status Writer::WriteMessageIndexes(ChunkIndex* chunk_index) {
  std::sort(chunk_channels_.begin(), chunk_channels_.end());
  scratch_.clear();
  const std::uint64_t first_offset = bytes_written_;
  for (const std::uint16_t channel_id : chunk_channels_) {
    std::vector<MessageIndexEntry>& entries = channel_states_[channel_id - 1].chunk_index;
    if (!std::is_sorted(entries.begin(), entries.end(), IndexEntryLess)) {
      std::sort(entries.begin(), entries.end(), IndexEntryLess);
    }
    chunk_index->message_index_offsets[channel_id] = first_offset + scratch_.size();
    AppendMessageIndexRecord(channel_id, entries, &scratch_);
    entries.clear();
  }
  chunk_index->message_index_length = scratch_.size();
  return WriteBytes(scratch_);
}

Statistics Writer::MakeStatistics() const {
  Statistics stats;
  stats.message_count = message_count_;
  stats.schema_count = static_cast<std::uint16_t>(schemas_.size());
  stats.channel_count = static_cast<std::uint32_t>(channels_.size());
  stats.attachment_count = 0;
  stats.metadata_count = metadata_count_;
  stats.chunk_count = static_cast<std::uint32_t>(chunk_indexes_.size());
  stats.message_start_time_ns = message_start_time_ns_;
  stats.message_end_time_ns = message_end_time_ns_;
  for (std::size_t i = 0; i < channel_states_.size(); ++i) {
    stats.channel_message_counts[static_cast<std::uint16_t>(i + 1)] =
        channel_states_[i].message_count;
  }
  return stats;
}

// Spec "Summary Section": records grouped by opcode, Channels before Statistics (required
// when channel_message_counts is not empty); then one Summary Offset per group; then the
// Footer, whose CRC covers the summary up to and including summary_offset_start.
Status Writer::WriteSummaryAndFooter() {
  scratch_.clear();
  AppendRecord(DataEnd{data_crc_.value()}, &scratch_);
  if (Status s = WriteBytes(scratch_); !s.ok) return s;

  const std::uint64_t summary_start = bytes_written_;
  std::vector<std::uint8_t> summary;
  std::vector<SummaryOffset> groups;
  const auto group = [&](Opcode opcode, const auto& append_records) {
    const std::size_t begin = summary.size();
    append_records();
    if (summary.size() > begin) {
      groups.push_back(SummaryOffset{
          static_cast<std::uint8_t>(opcode), summary_start + begin, summary.size() - begin});
    }
  };
  group(Opcode::kSchema, [&] {
    for (const Schema& s : schemas_) AppendRecord(s, &summary);
  });
  group(Opcode::kChannel, [&] {
    for (const Channel& c : channels_) AppendRecord(c, &summary);
  });
  group(Opcode::kStatistics, [&] { AppendRecord(MakeStatistics(), &summary); });
  group(Opcode::kChunkIndex, [&] {
    for (const ChunkIndex& c : chunk_indexes_) AppendRecord(c, &summary);
  });
  group(Opcode::kMetadataIndex, [&] {
    for (const MetadataIndex& m : metadata_indexes_) AppendRecord(m, &summary);
  });
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const SummaryOffset& g : groups) AppendRecord(g, &summary);

  AppendRecord(Footer{summary_start, summary_offset_start, 0}, &summary);
  const std::uint32_t crc = Crc32Of(std::span(summary).first(summary.size() - 4));
  StoreLe32(summary.data() + summary.size() - 4, crc);
  summary.insert(summary.end(), kMagic.begin(), kMagic.end());
  return WriteBytes(summary);
}

Status Writer::Close() {
  if (closed_) return close_status_;
  Status result = io_status_.ok ? CloseChunk() : io_status_;
  if (result.ok) result = WriteSummaryAndFooter();
  closed_ = true;
  if (fd_ >= 0) {
    const int closed = ::close(fd_);  // Linux closes the fd even when close fails
    fd_ = -1;
    if (closed != 0 && result.ok) result = IoError("close failed", errno);
  }
  close_status_ = result;
  return result;
}

}  // namespace lvt::mcap
