// MCAP reader (https://mcap.dev/spec) for complete, cut-off and damaged files.
//
// Opening reads the file's structure, not its messages:
//  * Indexed: the closing magic and Footer are present, the summary CRC (when not 0) matches,
//    every summary record parses and every Chunk Index / Metadata Index points at a record of
//    its kind. Schemas, channels, statistics and metadata come from the summary and messages
//    are read chunk by chunk through the Chunk Index records. Message records outside chunks
//    are not indexed (spec "Use of chunk records") and so not read in this mode.
//  * Scanned: otherwise (no summary, no Chunk Index, file cut off, SIGKILL, summary damaged)
//    the data section is walked record by record from the Header up to DataEnd or the first
//    record that is cut off or malformed beyond skipping. Every complete record before that
//    point is used: schemas, channels, metadata, chunks and Message records outside chunks.
//    recovered() is true when anything was wrong and problems() says what and where.
//
// The input is untrusted (the reader is fuzzed): every length is checked against the bytes
// present, a chunk whose uncompressed_size exceeds ReaderOptions::max_chunk_uncompressed_bytes
// or what its compressed size can give is refused before allocation, nothing recurses, no
// exception escapes. Unknown opcodes are skipped (spec "Records"). Errors from Open are only
// "cannot read the file" and "not an MCAP file" (no magic, or a record other than a Header
// after it); a file cut off anywhere after the magic is recovered from, never an error.
//
// A file is mmapped: it must not be truncated while a Reader is open (SIGBUS). A recorder that
// is still appending to it is fine; the Reader sees what was there at Open.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mcap/format.h"
#include "mcap/status.h"

namespace lvt::mcap {

struct RawRecord;

struct ReadProblem {
  std::uint64_t offset = 0;  // file offset of the record concerned
  std::string what = {};
};

struct ReaderOptions {
  // Chunks claiming more uncompressed bytes are skipped as damaged (and reported).
  std::uint64_t max_chunk_uncompressed_bytes = kMaxChunkUncompressedBytes;
  // Check each chunk's uncompressed_crc (when not 0) before using its records.
  bool verify_chunk_crc = true;
};

// What one pass over the messages met. problems is capped like Reader::problems(); the
// counters are not.
struct IterationReport {
  std::uint64_t messages = 0;          // handed to the callback
  std::uint64_t chunks_read = 0;       // decompressed and CRC-valid
  std::uint64_t chunks_skipped = 0;    // CRC mismatch, bad compressed data, malformed
  std::uint64_t messages_skipped = 0;  // malformed Message record, unknown channel
  std::vector<ReadProblem> problems = {};
};

inline constexpr std::size_t kMaxListedProblems = 100;

// Receives a message and its channel; both are valid during the call only. Return false to
// stop the pass.
using MessageCallback = std::function<bool(const Channel&, const MessageView&)>;

// For tools that copy a file (Repair): schemas and channels defined *inside* chunks (other
// writers put them there) are announced when first met, before the messages that use them.
struct RecordVisitor {
  std::function<void(const Schema&)> on_schema = {};
  std::function<void(const Channel&)> on_channel = {};
  MessageCallback on_message = {};
};

class Reader {
 public:
  // nullptr when the file cannot be read or is not MCAP; *status then names the file and why.
  static std::unique_ptr<Reader> Open(const std::filesystem::path& path,
                                      Status* status,
                                      ReaderOptions options = {});
  // The same from bytes in memory (fuzzing, tests); messages name the source "<memory>".
  static std::unique_ptr<Reader> FromBytes(std::vector<std::uint8_t> bytes,
                                           Status* status,
                                           ReaderOptions options = {});
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  const Header& header() const { return header_; }
  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  // Scanned mode lists the channels outside chunks (where lvt::mcap::Writer puts them);
  // channels that only exist inside chunks appear to ForEachRecord's on_channel.
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  const std::vector<Metadata>& metadata() const { return metadata_; }
  // The file's Statistics record, when its summary is usable.
  const std::optional<Statistics>& statistics() const { return statistics_; }
  // The summary's Chunk Index records (indexed mode), or one per chunk found by the scan
  // (then message_index_offsets is empty), in file order.
  const std::vector<ChunkIndex>& chunk_indexes() const { return chunk_indexes_; }
  bool indexed() const { return indexed_; }
  bool recovered() const { return !problems_.empty(); }
  // What Open found wrong, in file order (kMaxListedProblems at most, then one line saying
  // that more were left out).
  const std::vector<ReadProblem>& problems() const { return problems_; }
  std::uint64_t size_bytes() const { return data_.size(); }
  const std::string& source_name() const { return name_; }

  // Calls fn for every message in file order (chunk by chunk, in order within a chunk),
  // decompressing one chunk at a time. A chunk that fails its CRC or does not decompress is
  // skipped and the others are still read. Returns Ok when nothing was skipped, else an error
  // naming the count and the first problem; *report (optional) has the details. Stopping
  // early (fn returns false) is not an error.
  Status ForEachMessage(const MessageCallback& fn, IterationReport* report = nullptr) const;
  // The same with schemas and channels found inside chunks announced (RecordVisitor). A pass
  // keeps its state (decompression buffer, chunk definitions) to itself, so passes over one
  // Reader may run in several threads at once.
  Status ForEachRecord(const RecordVisitor& visitor, IterationReport* report = nullptr) const;

 private:
  struct Mapping;
  struct DataItem {
    std::uint64_t offset = 0;
    std::uint64_t end = 0;
    bool chunk = false;  // a Chunk record at offset, or a run of records with loose Messages
  };
  struct SummaryData;
  struct Pass;

  Reader(std::string name, ReaderOptions options);
  Status Init();
  void AddProblem(std::uint64_t offset, std::string what);
  bool LoadSummary(SummaryData* summary);
  bool ParseSummaryRecords(std::uint64_t begin, std::uint64_t end, SummaryData* summary);
  bool CheckSummaryTargets(SummaryData* summary);
  void UseSummary(SummaryData summary);
  void Scan(std::uint64_t end);
  void ScanChunk(const RawRecord& record);
  bool ReadChunk(const DataItem& item, Pass* pass) const;
  bool WalkRecords(std::span<const std::uint8_t> records,
                   std::uint64_t file_offset,
                   bool in_chunk,
                   Pass* pass) const;

  std::string name_;
  ReaderOptions options_;
  std::unique_ptr<Mapping> mapping_;
  std::vector<std::uint8_t> owned_;
  std::span<const std::uint8_t> data_;
  std::uint64_t data_start_ = 0;  // first byte after the Header

  Header header_;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::vector<Metadata> metadata_;
  std::optional<Statistics> statistics_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<DataItem> items_;  // what ForEachMessage visits, in file order
  std::vector<ReadProblem> problems_;
  bool indexed_ = false;
};

}  // namespace lvt::mcap
