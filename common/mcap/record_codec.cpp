#include "mcap/record_codec.h"

#include <cstring>

namespace lvt::mcap {

// ---- ByteWriter ----

void ByteWriter::U16(std::uint16_t v) {
  const std::size_t at = out_->size();
  out_->resize(at + 2);
  StoreLe16(out_->data() + at, v);
}

void ByteWriter::U32(std::uint32_t v) {
  const std::size_t at = out_->size();
  out_->resize(at + 4);
  StoreLe32(out_->data() + at, v);
}

void ByteWriter::U64(std::uint64_t v) {
  const std::size_t at = out_->size();
  out_->resize(at + 8);
  StoreLe64(out_->data() + at, v);
}

void ByteWriter::Raw(std::span<const std::uint8_t> bytes) {
  out_->insert(out_->end(), bytes.begin(), bytes.end());
}

void ByteWriter::String(std::string_view s) {
  U32(static_cast<std::uint32_t>(s.size()));
  out_->insert(out_->end(), s.begin(), s.end());
}

std::size_t ByteWriter::BeginLength32() {
  const std::size_t at = out_->size();
  U32(0);
  return at;
}

void ByteWriter::EndLength32(std::size_t length_pos) {
  StoreLe32(out_->data() + length_pos, static_cast<std::uint32_t>(out_->size() - length_pos - 4));
}

void ByteWriter::Map(const StringMap& map) {
  const std::size_t at = BeginLength32();
  for (const auto& [key, value] : map) {
    String(key);
    String(value);
  }
  EndLength32(at);
}

void ByteWriter::Map(const std::map<std::uint16_t, std::uint64_t>& map) {
  const std::size_t at = BeginLength32();
  for (const auto& [key, value] : map) {
    U16(key);
    U64(value);
  }
  EndLength32(at);
}

std::size_t ByteWriter::BeginRecord(Opcode opcode) {
  const std::size_t at = out_->size();
  U8(static_cast<std::uint8_t>(opcode));
  U64(0);
  return at;
}

void ByteWriter::EndRecord(std::size_t record_start) {
  StoreLe64(out_->data() + record_start + 1, out_->size() - record_start - kRecordPrefixBytes);
}

// ---- ByteCursor ----

bool ByteCursor::U8(std::uint8_t* v) {
  if (remaining() < 1) return false;
  *v = data_[pos_++];
  return true;
}

bool ByteCursor::U16(std::uint16_t* v) {
  if (remaining() < 2) return false;
  *v = static_cast<std::uint16_t>(data_[pos_] | data_[pos_ + 1] << 8);
  pos_ += 2;
  return true;
}

bool ByteCursor::U32(std::uint32_t* v) {
  if (remaining() < 4) return false;
  std::uint32_t x = 0;
  for (int i = 3; i >= 0; --i) x = x << 8 | data_[pos_ + static_cast<std::size_t>(i)];
  *v = x;
  pos_ += 4;
  return true;
}

bool ByteCursor::U64(std::uint64_t* v) {
  if (remaining() < 8) return false;
  std::uint64_t x = 0;
  for (int i = 7; i >= 0; --i) x = x << 8 | data_[pos_ + static_cast<std::size_t>(i)];
  *v = x;
  pos_ += 8;
  return true;
}

bool ByteCursor::Raw(std::uint64_t length, std::span<const std::uint8_t>* bytes) {
  if (length > remaining()) return false;
  *bytes = data_.subspan(pos_, static_cast<std::size_t>(length));
  pos_ += static_cast<std::size_t>(length);
  return true;
}

bool ByteCursor::String(std::string* s) {
  std::uint32_t length = 0;
  std::span<const std::uint8_t> bytes;
  if (!U32(&length) || !Raw(length, &bytes)) return false;
  s->assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return true;
}

bool ByteCursor::Bytes32(std::vector<std::uint8_t>* out) {
  std::uint32_t length = 0;
  std::span<const std::uint8_t> bytes;
  if (!U32(&length) || !Raw(length, &bytes)) return false;
  out->assign(bytes.begin(), bytes.end());
  return true;
}

bool ByteCursor::Map(StringMap* map) {
  std::uint32_t length = 0;
  std::span<const std::uint8_t> bytes;
  if (!U32(&length) || !Raw(length, &bytes)) return false;
  map->clear();
  // Each entry consumes at least 8 bytes, so the loop ends after at most length / 8 rounds.
  ByteCursor entries(bytes);
  while (entries.remaining() > 0) {
    std::string key;
    std::string value;
    if (!entries.String(&key) || !entries.String(&value)) return false;
    map->emplace(std::move(key), std::move(value));  // spec: duplicate keys are indeterminate
  }
  return true;
}

bool ByteCursor::Map(std::map<std::uint16_t, std::uint64_t>* map) {
  std::uint32_t length = 0;
  std::span<const std::uint8_t> bytes;
  if (!U32(&length) || !Raw(length, &bytes)) return false;
  map->clear();
  ByteCursor entries(bytes);
  while (entries.remaining() > 0) {
    std::uint16_t key = 0;
    std::uint64_t value = 0;
    if (!entries.U16(&key) || !entries.U64(&value)) return false;
    map->emplace(key, value);
  }
  return true;
}

// ---- Framing ----

RecordRead ReadRecordAt(std::span<const std::uint8_t> buffer,
                        std::uint64_t offset,
                        RawRecord* record) {
  if (offset >= buffer.size())
    return offset == buffer.size() ? RecordRead::kEnd : RecordRead::kTruncated;
  ByteCursor cursor(buffer.subspan(static_cast<std::size_t>(offset)));
  std::uint8_t opcode = 0;
  std::uint64_t length = 0;
  std::span<const std::uint8_t> content;
  if (!cursor.U8(&opcode) || !cursor.U64(&length) || !cursor.Raw(length, &content)) {
    return RecordRead::kTruncated;
  }
  record->opcode = opcode;
  record->offset = offset;
  record->content = content;
  return RecordRead::kOk;
}

// ---- Serialization ----

void AppendRecord(const Header& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kHeader);
  w.String(r.profile);
  w.String(r.library);
  w.EndRecord(at);
}

void AppendRecord(const Footer& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kFooter);
  w.U64(r.summary_start);
  w.U64(r.summary_offset_start);
  w.U32(r.summary_crc);
  w.EndRecord(at);
}

void AppendRecord(const Schema& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kSchema);
  w.U16(r.id);
  w.String(r.name);
  w.String(r.encoding);
  w.U32(static_cast<std::uint32_t>(r.data.size()));
  w.Raw(r.data);
  w.EndRecord(at);
}

void AppendRecord(const Channel& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kChannel);
  w.U16(r.id);
  w.U16(r.schema_id);
  w.String(r.topic);
  w.String(r.message_encoding);
  w.Map(r.metadata);
  w.EndRecord(at);
}

void AppendRecord(const MessageIndex& r, std::vector<std::uint8_t>* out) {
  AppendMessageIndexRecord(r.channel_id, r.records, out);
}

void AppendMessageIndexRecord(std::uint16_t channel_id,
                              std::span<const MessageIndexEntry> entries,
                              std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kMessageIndex);
  w.U16(channel_id);
  w.U32(static_cast<std::uint32_t>(entries.size() * 16));  // Array byte length
  for (const MessageIndexEntry& e : entries) {
    w.U64(e.log_time_ns);
    w.U64(e.offset);
  }
  w.EndRecord(at);
}

void AppendRecord(const ChunkIndex& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kChunkIndex);
  w.U64(r.message_start_time_ns);
  w.U64(r.message_end_time_ns);
  w.U64(r.chunk_start_offset);
  w.U64(r.chunk_length);
  w.Map(r.message_index_offsets);
  w.U64(r.message_index_length);
  w.String(r.compression);
  w.U64(r.compressed_size);
  w.U64(r.uncompressed_size);
  w.EndRecord(at);
}

void AppendRecord(const Statistics& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kStatistics);
  w.U64(r.message_count);
  w.U16(r.schema_count);
  w.U32(r.channel_count);
  w.U32(r.attachment_count);
  w.U32(r.metadata_count);
  w.U32(r.chunk_count);
  w.U64(r.message_start_time_ns);
  w.U64(r.message_end_time_ns);
  w.Map(r.channel_message_counts);
  w.EndRecord(at);
}

void AppendRecord(const Metadata& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kMetadata);
  w.String(r.name);
  w.Map(r.metadata);
  w.EndRecord(at);
}

void AppendRecord(const MetadataIndex& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kMetadataIndex);
  w.U64(r.offset);
  w.U64(r.length);
  w.String(r.name);
  w.EndRecord(at);
}

void AppendRecord(const SummaryOffset& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kSummaryOffset);
  w.U8(r.group_opcode);
  w.U64(r.group_start);
  w.U64(r.group_length);
  w.EndRecord(at);
}

void AppendRecord(const DataEnd& r, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kDataEnd);
  w.U32(r.data_section_crc);
  w.EndRecord(at);
}

void AppendMessageRecord(const MessageView& m, std::vector<std::uint8_t>* out) {
  const std::size_t at = out->size();
  const std::uint64_t content = kMessageFixedBytes + m.data.size();
  out->resize(at + kRecordPrefixBytes + content);
  std::uint8_t* p = out->data() + at;
  p[0] = static_cast<std::uint8_t>(Opcode::kMessage);
  StoreLe64(p + 1, content);
  StoreLe16(p + 9, m.channel_id);
  StoreLe32(p + 11, m.sequence);
  StoreLe64(p + 15, m.log_time_ns);
  StoreLe64(p + 23, m.publish_time_ns);
  if (!m.data.empty()) std::memcpy(p + 31, m.data.data(), m.data.size());
}

void AppendChunkPrefix(const Chunk& c, std::uint64_t record_bytes, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  const std::size_t at = w.BeginRecord(Opcode::kChunk);
  w.U64(c.message_start_time_ns);
  w.U64(c.message_end_time_ns);
  w.U64(c.uncompressed_size);
  w.U32(c.uncompressed_crc);
  w.String(c.compression);
  w.U64(record_bytes);
  w.EndRecord(at);
  // The content length covers the records that follow, which are not in `out`.
  StoreLe64(out->data() + at + 1, out->size() - at - kRecordPrefixBytes + record_bytes);
}

// ---- Parsing ----

bool ParseRecord(std::span<const std::uint8_t> content, Header* r) {
  ByteCursor c(content);
  return c.String(&r->profile) && c.String(&r->library);
}

bool ParseRecord(std::span<const std::uint8_t> content, Footer* r) {
  ByteCursor c(content);
  return c.U64(&r->summary_start) && c.U64(&r->summary_offset_start) && c.U32(&r->summary_crc);
}

bool ParseRecord(std::span<const std::uint8_t> content, Schema* r) {
  ByteCursor c(content);
  return c.U16(&r->id) && c.String(&r->name) && c.String(&r->encoding) && c.Bytes32(&r->data);
}

bool ParseRecord(std::span<const std::uint8_t> content, Channel* r) {
  ByteCursor c(content);
  return c.U16(&r->id) && c.U16(&r->schema_id) && c.String(&r->topic) &&
         c.String(&r->message_encoding) && c.Map(&r->metadata);
}

bool ParseRecord(std::span<const std::uint8_t> content, MessageView* r) {
  ByteCursor c(content);
  if (!c.U16(&r->channel_id) || !c.U32(&r->sequence) || !c.U64(&r->log_time_ns) ||
      !c.U64(&r->publish_time_ns)) {
    return false;
  }
  r->data = c.rest();
  return true;
}

bool ParseRecord(std::span<const std::uint8_t> content, Chunk* r) {
  ByteCursor c(content);
  std::uint64_t records_length = 0;
  return c.U64(&r->message_start_time_ns) && c.U64(&r->message_end_time_ns) &&
         c.U64(&r->uncompressed_size) && c.U32(&r->uncompressed_crc) && c.String(&r->compression) &&
         c.U64(&records_length) && c.Raw(records_length, &r->records);
}

bool ParseRecord(std::span<const std::uint8_t> content, MessageIndex* r) {
  ByteCursor c(content);
  std::uint32_t array_length = 0;
  std::span<const std::uint8_t> array;
  if (!c.U16(&r->channel_id) || !c.U32(&array_length) || !c.Raw(array_length, &array) ||
      array.size() % 16 != 0) {
    return false;
  }
  r->records.clear();
  r->records.reserve(array.size() / 16);  // bounded by the bytes present
  ByteCursor entries(array);
  while (entries.remaining() > 0) {
    MessageIndexEntry e;
    if (!entries.U64(&e.log_time_ns) || !entries.U64(&e.offset)) return false;
    r->records.push_back(e);
  }
  return true;
}

bool ParseRecord(std::span<const std::uint8_t> content, ChunkIndex* r) {
  ByteCursor c(content);
  return c.U64(&r->message_start_time_ns) && c.U64(&r->message_end_time_ns) &&
         c.U64(&r->chunk_start_offset) && c.U64(&r->chunk_length) &&
         c.Map(&r->message_index_offsets) && c.U64(&r->message_index_length) &&
         c.String(&r->compression) && c.U64(&r->compressed_size) && c.U64(&r->uncompressed_size);
}

bool ParseRecord(std::span<const std::uint8_t> content, Attachment* r) {
  ByteCursor c(content);
  std::uint64_t data_length = 0;
  return c.U64(&r->log_time_ns) && c.U64(&r->create_time_ns) && c.String(&r->name) &&
         c.String(&r->media_type) && c.U64(&data_length) && c.Raw(data_length, &r->data) &&
         c.U32(&r->crc);
}

bool ParseRecord(std::span<const std::uint8_t> content, AttachmentIndex* r) {
  ByteCursor c(content);
  return c.U64(&r->offset) && c.U64(&r->length) && c.U64(&r->log_time_ns) &&
         c.U64(&r->create_time_ns) && c.U64(&r->data_size) && c.String(&r->name) &&
         c.String(&r->media_type);
}

bool ParseRecord(std::span<const std::uint8_t> content, Statistics* r) {
  ByteCursor c(content);
  return c.U64(&r->message_count) && c.U16(&r->schema_count) && c.U32(&r->channel_count) &&
         c.U32(&r->attachment_count) && c.U32(&r->metadata_count) && c.U32(&r->chunk_count) &&
         c.U64(&r->message_start_time_ns) && c.U64(&r->message_end_time_ns) &&
         c.Map(&r->channel_message_counts);
}

bool ParseRecord(std::span<const std::uint8_t> content, Metadata* r) {
  ByteCursor c(content);
  return c.String(&r->name) && c.Map(&r->metadata);
}

bool ParseRecord(std::span<const std::uint8_t> content, MetadataIndex* r) {
  ByteCursor c(content);
  return c.U64(&r->offset) && c.U64(&r->length) && c.String(&r->name);
}

bool ParseRecord(std::span<const std::uint8_t> content, SummaryOffset* r) {
  ByteCursor c(content);
  return c.U8(&r->group_opcode) && c.U64(&r->group_start) && c.U64(&r->group_length);
}

bool ParseRecord(std::span<const std::uint8_t> content, DataEnd* r) {
  ByteCursor c(content);
  return c.U32(&r->data_section_crc);
}

}  // namespace lvt::mcap
