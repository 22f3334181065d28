// One pass over the messages of an opened file: chunks are decompressed one at a time into a
// buffer reused for the whole pass; uncompressed chunks and loose messages are read in place.
#include <utility>

#include "mcap/compression.h"
#include "mcap/crc32.h"
#include "mcap/reader.h"
#include "mcap/record_codec.h"

namespace lvt::mcap {

struct Reader::Pass {
  const RecordVisitor* visitor = nullptr;
  IterationReport* report = nullptr;
  Decompressor decompressor;
  std::vector<std::uint8_t> buffer;
  // Definitions met inside chunks that Open did not know (other writers put them there).
  std::map<std::uint16_t, Schema> chunk_schemas;
  std::map<std::uint16_t, Channel> chunk_channels;

  void Problem(std::uint64_t offset, std::string what) const {
    std::vector<ReadProblem>& problems = report->problems;
    if (problems.size() < kMaxListedProblems) {
      problems.push_back(ReadProblem{offset, std::move(what)});
    } else if (problems.size() == kMaxListedProblems) {
      problems.push_back(ReadProblem{offset, "more problems follow, not listed"});
    }
  }
  void SkipChunk(std::uint64_t offset, const std::string& why) const {
    ++report->chunks_skipped;
    Problem(offset, "chunk skipped: " + why);
  }
};

Status Reader::ForEachMessage(const MessageCallback& fn, IterationReport* report) const {
  RecordVisitor visitor;
  visitor.on_message = fn;
  return ForEachRecord(visitor, report);
}

Status Reader::ForEachRecord(const RecordVisitor& visitor, IterationReport* report) const {
  IterationReport local;
  Pass pass;
  pass.visitor = &visitor;
  pass.report = report != nullptr ? report : &local;
  *pass.report = IterationReport{};
  for (const DataItem& item : items_) {
    const bool go_on =
        item.chunk
            ? ReadChunk(item, &pass)
            : WalkRecords(
                  data_.subspan(item.offset, item.end - item.offset), item.offset, false, &pass);
    if (!go_on) break;
  }
  const IterationReport& r = *pass.report;
  if (r.problems.empty()) return Status::Ok();
  return Status::Error(name_ + ": " + std::to_string(r.chunks_skipped) + " chunk(s) and " +
                       std::to_string(r.messages_skipped) +
                       " message(s) skipped; first at offset " +
                       std::to_string(r.problems.front().offset) + ": " + r.problems.front().what);
}

// Returns false when the callback asked to stop.
bool Reader::ReadChunk(const DataItem& item, Pass* pass) const {
  RawRecord record;
  Chunk chunk;
  if (ReadRecordAt(data_.first(item.end), item.offset, &record) != RecordRead::kOk ||
      record.opcode != static_cast<std::uint8_t>(Opcode::kChunk) ||
      !ParseRecord(record.content, &chunk)) {
    pass->SkipChunk(item.offset, "malformed Chunk record");
    return true;
  }
  const std::optional<Compression> compression = CompressionFromRecordName(chunk.compression);
  if (!compression) {
    pass->SkipChunk(item.offset, "unknown compression \"" + chunk.compression + "\"");
    return true;
  }
  if (chunk.uncompressed_size > options_.max_chunk_uncompressed_bytes) {
    pass->SkipChunk(item.offset,
                    "uncompressed_size " + std::to_string(chunk.uncompressed_size) +
                        " is above the limit of " +
                        std::to_string(options_.max_chunk_uncompressed_bytes));
    return true;
  }
  std::span<const std::uint8_t> records = chunk.records;
  if (*compression != Compression::kNone || records.size() != chunk.uncompressed_size) {
    const std::string error = pass->decompressor.Decompress(
        *compression, chunk.records, chunk.uncompressed_size, &pass->buffer);
    if (!error.empty()) {
      pass->SkipChunk(item.offset, error);
      return true;
    }
    records = pass->buffer;
  }
  if (options_.verify_chunk_crc && chunk.uncompressed_crc != 0) {
    const std::uint32_t crc = Crc32Of(records);
    if (crc != chunk.uncompressed_crc) {
      pass->SkipChunk(item.offset,
                      "CRC mismatch (computed " + Hex(crc) + ", chunk says " +
                          Hex(chunk.uncompressed_crc) + ")");
      return true;
    }
  }
  ++pass->report->chunks_read;
  return WalkRecords(records, item.offset, true, pass);
}

// Walks the records of a chunk (in_chunk) or a run of top-level records. file_offset locates
// problems: the record itself outside chunks, the chunk inside them. Returns false when the
// callback asked to stop.
bool Reader::WalkRecords(std::span<const std::uint8_t> records,
                         std::uint64_t file_offset,
                         bool in_chunk,
                         Pass* pass) const {
  const RecordVisitor& visitor = *pass->visitor;
  IterationReport& report = *pass->report;
  for (std::uint64_t offset = 0; offset < records.size();) {
    RawRecord r;
    const std::uint64_t where = in_chunk ? file_offset : file_offset + offset;
    if (ReadRecordAt(records, offset, &r) != RecordRead::kOk) {
      pass->Problem(where,
                    "record at chunk offset " + std::to_string(offset) +
                        " runs past the end of the chunk; the rest of the chunk is lost");
      return true;
    }
    offset += r.total_length();
    const Opcode opcode = static_cast<Opcode>(r.opcode);
    if (opcode == Opcode::kMessage) {
      MessageView message;
      if (!ParseRecord(r.content, &message)) {
        ++report.messages_skipped;
        pass->Problem(where, "malformed Message record skipped");
        continue;
      }
      const Channel* channel = nullptr;
      if (auto it = channels_.find(message.channel_id); it != channels_.end()) {
        channel = &it->second;
      } else if (auto jt = pass->chunk_channels.find(message.channel_id);
                 jt != pass->chunk_channels.end()) {
        channel = &jt->second;
      }
      if (channel == nullptr) {
        ++report.messages_skipped;
        pass->Problem(where, "message on unknown channel " + std::to_string(message.channel_id));
        continue;
      }
      ++report.messages;
      if (visitor.on_message && !visitor.on_message(*channel, message)) return false;
    } else if (in_chunk && opcode == Opcode::kSchema) {
      Schema s;
      if (ParseRecord(r.content, &s) && s.id != 0 && !schemas_.contains(s.id) &&
          !pass->chunk_schemas.contains(s.id)) {
        if (visitor.on_schema) visitor.on_schema(s);
        pass->chunk_schemas.emplace(s.id, std::move(s));
      }
    } else if (in_chunk && opcode == Opcode::kChannel) {
      Channel c;
      if (ParseRecord(r.content, &c) && !channels_.contains(c.id) &&
          !pass->chunk_channels.contains(c.id)) {
        if (visitor.on_channel) visitor.on_channel(c);
        pass->chunk_channels.emplace(c.id, std::move(c));
      }
    }
  }
  return true;
}

}  // namespace lvt::mcap
