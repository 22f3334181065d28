// MCAP writer (https://mcap.dev/spec) built for a recorder that may be killed at any moment.
//
// File layout it writes:
//   Magic Header
//   { Schema | Channel | Metadata }   written at once when added, outside chunks
//   { Chunk MessageIndex... }         one Chunk per chunk_size_bytes of messages (or Flush)
//   DataEnd                           at Close
//   Schema... Channel... Statistics ChunkIndex... MetadataIndex...   summary, grouped by opcode
//   SummaryOffset...                  one per group
//   Footer Magic
//
// Crash safety: every record is handed to the OS with write(2) as soon as it is complete
// (Schema/Channel/Metadata when added, a chunk and its Message Index records when the chunk
// closes), so after SIGKILL the file holds every complete chunk and the channels they use,
// and Reader recovers them (reader.h). Messages of the chunk still open in memory are lost;
// call Flush() on a timer to bound that loss. write(2) is not fsync: a power cut may lose
// what the kernel had not written back yet.
//
// Errors: an I/O failure (disk full, EIO) is sticky: the call returns it (message = path and
// the errno text), and every later call returns the same error without writing. Nothing
// aborts or throws. Not thread-safe: one thread writes, or the caller locks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mcap/compression.h"
#include "mcap/crc32.h"
#include "mcap/format.h"
#include "mcap/status.h"

namespace lvt::mcap {

struct WriterOptions {
  std::string profile = {};     // Header profile: "" or e.g. "lvt"
  std::string library = "lvt";  // Header library: who wrote the file
  Compression compression = Compression::kZstd;
  std::uint64_t chunk_size_bytes = 1u << 20;  // uncompressed records that close a chunk
  int zstd_level = 1;                         // fast: the recorder must keep up with the lab
};

class Writer {
 public:
  // Creates (or truncates) `path` and writes the magic and Header. On failure returns nullptr
  // and *status says why.
  static std::unique_ptr<Writer> Open(const std::filesystem::path& path,
                                      WriterOptions options,
                                      Status* status);
  // Closes the file if Close() was not called; the status of that Close is lost.
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Registers a schema and writes its record now. Ids are 1, 2, ... in order of addition.
  // Returns 0 on failure (writer failed or closed, 65535 schemas); status() says why.
  std::uint16_t AddSchema(std::string name,
                          std::string encoding,
                          std::span<const std::uint8_t> data);
  // Registers a channel and writes its record now. schema_id is 0 (no schema) or an id from
  // AddSchema. Ids are 1, 2, ... in order of addition. Returns 0 on failure (unknown schema,
  // 65535 channels, writer failed or closed); status() says why.
  std::uint16_t AddChannel(std::uint16_t schema_id,
                           std::string topic,
                           std::string message_encoding,
                           StringMap metadata = {});
  // Appends a message to the open chunk, closing (compressing, writing) the chunk when it
  // reaches chunk_size_bytes. An unknown channel or a message too large for a chunk is refused
  // without harm to the writer. log times need not increase; the Message Index records are
  // sorted by log time anyway.
  Status WriteMessage(std::uint16_t channel_id,
                      std::uint32_t sequence,
                      std::uint64_t log_time_ns,
                      std::uint64_t publish_time_ns,
                      std::span<const std::uint8_t> data);
  // Writes a Metadata record now (outside chunks); the summary lists it in a Metadata Index.
  Status WriteMetadata(std::string name, StringMap metadata);
  // Closes the open chunk now if it holds messages (no-op otherwise).
  Status Flush();
  // Writes the last chunk, DataEnd (with the CRC of every byte before it), the summary,
  // Summary Offset records, Footer (with the summary CRC) and the closing magic, then closes
  // the file. A second call returns the first call's result.
  Status Close();

  // Ok, or the first I/O failure, or else why the last AddSchema/AddChannel returned 0.
  const Status& status() const { return io_status_.ok ? last_error_ : io_status_; }
  const std::filesystem::path& path() const { return path_; }
  // Bytes in the file so far (the open chunk is not among them).
  std::uint64_t bytes_written() const { return bytes_written_; }
  // Messages accepted, including those in the open chunk.
  std::uint64_t message_count() const { return message_count_; }
  std::uint64_t channel_message_count(std::uint16_t channel_id) const;
  std::uint32_t chunk_count() const { return static_cast<std::uint32_t>(chunk_indexes_.size()); }
  // Uncompressed record bytes waiting in the open chunk.
  std::uint64_t buffered_bytes() const { return chunk_records_.size(); }

 private:
  struct ChannelState {
    std::uint64_t message_count = 0;
    std::vector<MessageIndexEntry> chunk_index = {};  // this chunk's messages; kept allocated
  };

  Writer(std::filesystem::path path, WriterOptions options, int fd);
  Status WriteBytes(std::span<const std::uint8_t> bytes);
  Status IoError(const char* what, int error_number);
  Status Invalid(std::string what) const;  // a refused call; the writer stays usable
  Status Refuse(std::string what);         // the same, kept for status()
  Status Usable() const;
  Status CloseChunk();
  Status WriteMessageIndexes(ChunkIndex* chunk_index);
  Status WriteSummaryAndFooter();
  Statistics MakeStatistics() const;

  std::filesystem::path path_;
  WriterOptions options_;
  int fd_ = -1;
  bool closed_ = false;
  Status io_status_ = {};
  Status last_error_ = {};
  Status close_status_ = {};

  Crc32 data_crc_;  // every byte written before DataEnd
  std::uint64_t bytes_written_ = 0;

  std::vector<Schema> schemas_;    // id = index + 1
  std::vector<Channel> channels_;  // id = index + 1
  std::vector<ChannelState> channel_states_;
  std::uint32_t metadata_count_ = 0;

  // The open chunk.
  std::vector<std::uint8_t> chunk_records_;
  std::vector<std::uint16_t> chunk_channels_;  // channels with messages in it
  std::uint64_t chunk_start_time_ns_ = 0;
  std::uint64_t chunk_end_time_ns_ = 0;
  std::uint64_t chunk_message_count_ = 0;

  Compressor compressor_;
  std::vector<std::uint8_t> compressed_;  // reused between chunks
  std::vector<std::uint8_t> scratch_;     // record prefixes and message indexes

  std::uint64_t message_count_ = 0;
  std::uint64_t message_start_time_ns_ = 0;
  std::uint64_t message_end_time_ns_ = 0;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;
};

}  // namespace lvt::mcap
