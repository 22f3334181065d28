// The MCAP container format (https://mcap.dev/spec, major version 0): magic, opcodes and one
// struct per record kind, with the fields in the order and width the specification gives.
// Times are `Timestamp` in the spec: uint64 nanoseconds since an epoch the user understands
// (the recorder uses the lab clock), hence the `_ns` suffix on every time field.
//
// These structs are plain values; record_codec.h turns them into bytes and back.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lvt::mcap {

// Spec "Magic": 0x89 "MCAP" then the major version byte ('0'), "\r\n". At both ends of a file.
inline constexpr std::array<std::uint8_t, 8> kMagic = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

// Spec "Records": 0x01-0x7F reserved for MCAP, 0x80-0xFF private, 0x00 invalid.
enum class Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Every record is <opcode:uint8><content length:uint64><content>.
inline constexpr std::uint64_t kRecordPrefixBytes = 1 + 8;
// The Footer never grows (spec "Records"): 8 + 8 + 4 content bytes, so a reader finds it at a
// fixed distance from the end of the file.
inline constexpr std::uint64_t kFooterContentBytes = 8 + 8 + 4;
inline constexpr std::uint64_t kFooterRecordBytes = kRecordPrefixBytes + kFooterContentBytes;
// Fixed part of a Message record's content before its data (channel, sequence, two times).
inline constexpr std::uint64_t kMessageFixedBytes = 2 + 4 + 8 + 8;

// The largest uncompressed chunk the writer produces and the reader's default limit (a reader
// refuses larger chunks as absurd rather than allocate what a length field claims). A single
// message must fit in it.
inline constexpr std::uint64_t kMaxChunkUncompressedBytes = std::uint64_t{1} << 30;

// Chunk compression (spec "Registry": "lz4", "zstd", or "" for none). "lz4" is the LZ4 *frame*
// format, as the other MCAP readers expect.
enum class Compression { kNone, kZstd, kLz4 };

// The name of the Chunk `compression` field: "", "zstd", "lz4".
std::string_view CompressionName(Compression compression);
// Parses a user's choice: "none" (or ""), "zstd", "lz4"; nullopt for anything else.
std::optional<Compression> ParseCompression(std::string_view name);
// Parses the Chunk field itself ("", "zstd", "lz4"); nullopt for an unknown compression.
std::optional<Compression> CompressionFromRecordName(std::string_view name);

using StringMap = std::map<std::string, std::string>;

struct Header {  // op 0x01
  std::string profile = {};
  std::string library = {};
};

struct Footer {                            // op 0x02
  std::uint64_t summary_start = 0;         // 0: no summary section
  std::uint64_t summary_offset_start = 0;  // 0: no Summary Offset records
  std::uint32_t summary_crc = 0;           // 0: not available
};

struct Schema {  // op 0x03; id 0 is invalid (readers ignore it)
  std::uint16_t id = 0;
  std::string name = {};
  std::string encoding = {};  // "" means no schema; then data is empty
  std::vector<std::uint8_t> data = {};
};

struct Channel {  // op 0x04
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  // 0: no schema
  std::string topic = {};
  std::string message_encoding = {};
  StringMap metadata = {};
};

// A Message record (op 0x05) as the reader hands it out: `data` points into the reader's
// buffers and is valid only during the callback that receives it.
struct MessageView {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::span<const std::uint8_t> data = {};
};

// A Chunk record (op 0x06) without its payload copied: `records` points into the input.
struct Chunk {
  std::uint64_t message_start_time_ns = 0;
  std::uint64_t message_end_time_ns = 0;
  std::uint64_t uncompressed_size = 0;
  std::uint32_t uncompressed_crc = 0;  // 0: do not validate
  std::string compression = {};
  std::span<const std::uint8_t> records = {};
};

struct MessageIndexEntry {
  std::uint64_t log_time_ns = 0;
  std::uint64_t offset = 0;  // of the Message record in the uncompressed chunk records
};

struct MessageIndex {  // op 0x07
  std::uint16_t channel_id = 0;
  std::vector<MessageIndexEntry> records = {};
};

struct ChunkIndex {  // op 0x08
  std::uint64_t message_start_time_ns = 0;
  std::uint64_t message_end_time_ns = 0;
  std::uint64_t chunk_start_offset = 0;
  std::uint64_t chunk_length = 0;  // whole record, opcode and length prefix included
  std::map<std::uint16_t, std::uint64_t> message_index_offsets = {};  // channel id -> file offset
  std::uint64_t message_index_length = 0;
  std::string compression = {};
  std::uint64_t compressed_size = 0;
  std::uint64_t uncompressed_size = 0;
};

// The writer does not write attachments; the reader parses and skips them.
struct Attachment {  // op 0x09
  std::uint64_t log_time_ns = 0;
  std::uint64_t create_time_ns = 0;
  std::string name = {};
  std::string media_type = {};
  std::span<const std::uint8_t> data = {};
  std::uint32_t crc = 0;
};

struct AttachmentIndex {  // op 0x0A
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t create_time_ns = 0;
  std::uint64_t data_size = 0;
  std::string name = {};
  std::string media_type = {};
};

struct Statistics {  // op 0x0B
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time_ns = 0;  // 0 when there are no messages
  std::uint64_t message_end_time_ns = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts = {};
};

struct Metadata {  // op 0x0C
  std::string name = {};
  StringMap metadata = {};
};

struct MetadataIndex {  // op 0x0D
  std::uint64_t offset = 0;
  std::uint64_t length = 0;  // whole record, opcode and length prefix included
  std::string name = {};
};

struct SummaryOffset {  // op 0x0E
  std::uint8_t group_opcode = 0;
  std::uint64_t group_start = 0;
  std::uint64_t group_length = 0;
};

struct DataEnd {                       // op 0x0F
  std::uint32_t data_section_crc = 0;  // 0: not available
};

}  // namespace lvt::mcap
