// Bytes <-> records (spec "Serialization"): little-endian integers; String = uint32 byte length
// + UTF-8 bytes; Map = uint32 byte length + key/value entries; every record framed as
// <opcode:uint8><content length:uint64><content>.
//
// The parsing half is used on untrusted input. Every read checks the bytes left, a length
// field never allocates more than the bytes it claims are present (so memory stays bounded by
// the input), nothing recurses, and a malformed record makes the function return false; none
// of them throws. Strings are not checked to be UTF-8 (the reader passes them on as bytes).
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mcap/format.h"

namespace lvt::mcap {

// Little-endian stores into raw memory (the writer's hot path builds Message records in place).
inline void StoreLe16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void StoreLe32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void StoreLe64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// "0x1f": opcodes and CRCs in the reader's problem texts.
inline std::string Hex(std::uint64_t v) {
  char digits[16];
  const auto end = std::to_chars(digits, digits + sizeof digits, v, 16).ptr;
  return "0x" + std::string(digits, end);
}

// Appends serialized values to a byte vector it does not own.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>* out) : out_(out) {}

  void U8(std::uint8_t v) { out_->push_back(v); }
  void U16(std::uint16_t v);
  void U32(std::uint32_t v);
  void U64(std::uint64_t v);
  void Raw(std::span<const std::uint8_t> bytes);
  void String(std::string_view s);                              // uint32 length + bytes
  void Map(const StringMap& map);                               // Map<string, string>
  void Map(const std::map<std::uint16_t, std::uint64_t>& map);  // Map<uint16, uint64>

  // Record framing: BeginRecord writes the opcode and a length placeholder and returns where
  // the record starts; EndRecord fills in the content length.
  std::size_t BeginRecord(Opcode opcode);
  void EndRecord(std::size_t record_start);

 private:
  std::size_t BeginLength32();
  void EndLength32(std::size_t length_pos);

  std::vector<std::uint8_t>* out_;
};

// Reads serialized values from a span; every getter returns false (and leaves the cursor
// unusable for further meaning) if the bytes are not there.
class ByteCursor {
 public:
  explicit ByteCursor(std::span<const std::uint8_t> data) : data_(data) {}

  bool U8(std::uint8_t* v);
  bool U16(std::uint16_t* v);
  bool U32(std::uint32_t* v);
  bool U64(std::uint64_t* v);
  bool Raw(std::uint64_t length, std::span<const std::uint8_t>* bytes);
  bool String(std::string* s);
  bool Bytes32(std::vector<std::uint8_t>* bytes);  // uint32 length-prefixed, copied
  bool Map(StringMap* map);
  bool Map(std::map<std::uint16_t, std::uint64_t>* map);

  std::size_t remaining() const { return data_.size() - pos_; }
  std::size_t position() const { return pos_; }
  std::span<const std::uint8_t> rest() const { return data_.subspan(pos_); }

 private:
  std::span<const std::uint8_t> data_;
  std::size_t pos_ = 0;
};

// One framed record located in a buffer.
struct RawRecord {
  std::uint8_t opcode = 0;
  std::uint64_t offset = 0;  // of the opcode byte, in the buffer given
  std::span<const std::uint8_t> content = {};
  std::uint64_t total_length() const { return kRecordPrefixBytes + content.size(); }
};

enum class RecordRead {
  kOk,
  kEnd,        // offset is exactly the end of the buffer
  kTruncated,  // a prefix or content runs past the end of the buffer
};

// Locates the record at `offset` of `buffer`.
RecordRead ReadRecordAt(std::span<const std::uint8_t> buffer,
                        std::uint64_t offset,
                        RawRecord* record);

// ---- Serialization of whole records (opcode + length + content), appended to `out` ----
void AppendRecord(const Header& r, std::vector<std::uint8_t>* out);
void AppendRecord(const Footer& r, std::vector<std::uint8_t>* out);
void AppendRecord(const Schema& r, std::vector<std::uint8_t>* out);
void AppendRecord(const Channel& r, std::vector<std::uint8_t>* out);
void AppendRecord(const MessageIndex& r, std::vector<std::uint8_t>* out);
void AppendRecord(const ChunkIndex& r, std::vector<std::uint8_t>* out);
void AppendRecord(const Statistics& r, std::vector<std::uint8_t>* out);
void AppendRecord(const Metadata& r, std::vector<std::uint8_t>* out);
void AppendRecord(const MetadataIndex& r, std::vector<std::uint8_t>* out);
void AppendRecord(const SummaryOffset& r, std::vector<std::uint8_t>* out);
void AppendRecord(const DataEnd& r, std::vector<std::uint8_t>* out);
// A Message Index record from entries the caller keeps (the writer reuses its vectors).
void AppendMessageIndexRecord(std::uint16_t channel_id,
                              std::span<const MessageIndexEntry> entries,
                              std::vector<std::uint8_t>* out);
// A Message record, written in place with one resize (no temporary).
void AppendMessageRecord(const MessageView& message, std::vector<std::uint8_t>* out);
// The Chunk record up to and including the uint64 length of `records`; the caller appends
// the `record_bytes` compressed bytes themselves. The record length counts them.
void AppendChunkPrefix(const Chunk& chunk_without_records,
                       std::uint64_t record_bytes,
                       std::vector<std::uint8_t>* out);

// ---- Parsing of record *content* (after the opcode and length) ----
// Fields added after the known ones by a later minor version are ignored (spec "Records"),
// except where the format leaves no room for them (Message data takes the rest).
bool ParseRecord(std::span<const std::uint8_t> content, Header* r);
bool ParseRecord(std::span<const std::uint8_t> content, Footer* r);
bool ParseRecord(std::span<const std::uint8_t> content, Schema* r);
bool ParseRecord(std::span<const std::uint8_t> content, Channel* r);
bool ParseRecord(std::span<const std::uint8_t> content, MessageView* r);
bool ParseRecord(std::span<const std::uint8_t> content, Chunk* r);
bool ParseRecord(std::span<const std::uint8_t> content, MessageIndex* r);
bool ParseRecord(std::span<const std::uint8_t> content, ChunkIndex* r);
bool ParseRecord(std::span<const std::uint8_t> content, Attachment* r);
bool ParseRecord(std::span<const std::uint8_t> content, AttachmentIndex* r);
bool ParseRecord(std::span<const std::uint8_t> content, Statistics* r);
bool ParseRecord(std::span<const std::uint8_t> content, Metadata* r);
bool ParseRecord(std::span<const std::uint8_t> content, MetadataIndex* r);
bool ParseRecord(std::span<const std::uint8_t> content, SummaryOffset* r);
bool ParseRecord(std::span<const std::uint8_t> content, DataEnd* r);

}  // namespace lvt::mcap
