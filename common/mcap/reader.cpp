// Opening: magic, Header, then the summary (indexed mode) or a scan of the data section.
#include "mcap/reader.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <system_error>
#include <utility>

#include "mcap/crc32.h"
#include "mcap/record_codec.h"

namespace lvt::mcap {
namespace {

bool HasMagicAt(std::span<const std::uint8_t> data, std::uint64_t offset) {
  return offset <= data.size() && data.size() - offset >= kMagic.size() &&
         std::memcmp(data.data() + offset, kMagic.data(), kMagic.size()) == 0;
}

}  // namespace

struct Reader::Mapping {
  void* address = nullptr;
  std::size_t size = 0;
  ~Mapping() {
    if (address != nullptr) ::munmap(address, size);
  }
};

// Everything the summary says, committed to the Reader only when all of it checks out.
struct Reader::SummaryData {
  bool has_summary = false;    // Footer.summary_start != 0
  std::uint64_t data_end = 0;  // where the data section ends: summary start or the Footer
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::optional<Statistics> statistics;
  std::vector<ChunkIndex> chunk_indexes;
  std::vector<MetadataIndex> metadata_indexes;
  std::vector<Metadata> metadata;
};

Reader::Reader(std::string name, ReaderOptions options)
    : name_(std::move(name)), options_(options) {}

Reader::~Reader() = default;

std::unique_ptr<Reader> Reader::Open(const std::filesystem::path& path,
                                     Status* status,
                                     ReaderOptions options) {
  const std::string name = path.string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *status = Status::Error(name + ": cannot open: " + std::generic_category().message(errno));
    return nullptr;
  }
  struct stat st = {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    *status = Status::Error(name + ": not a regular file");
    return nullptr;
  }
  std::unique_ptr<Reader> reader(new Reader(name, options));
  if (st.st_size > 0) {
    const auto size = static_cast<std::size_t>(st.st_size);
    void* address = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (address == MAP_FAILED) {
      const int error_number = errno;
      ::close(fd);
      *status =
          Status::Error(name + ": cannot map: " + std::generic_category().message(error_number));
      return nullptr;
    }
    reader->mapping_ = std::make_unique<Mapping>();
    reader->mapping_->address = address;
    reader->mapping_->size = size;
    reader->data_ = std::span(static_cast<const std::uint8_t*>(address), size);
  }
  ::close(fd);  // the mapping stays valid
  *status = reader->Init();
  if (!status->ok) return nullptr;
  return reader;
}

std::unique_ptr<Reader> Reader::FromBytes(std::vector<std::uint8_t> bytes,
                                          Status* status,
                                          ReaderOptions options) {
  std::unique_ptr<Reader> reader(new Reader("<memory>", options));
  reader->owned_ = std::move(bytes);
  reader->data_ = reader->owned_;
  *status = reader->Init();
  if (!status->ok) return nullptr;
  return reader;
}

void Reader::AddProblem(std::uint64_t offset, std::string what) {
  if (problems_.size() < kMaxListedProblems) {
    problems_.push_back(ReadProblem{offset, std::move(what)});
  } else if (problems_.size() == kMaxListedProblems) {
    problems_.push_back(ReadProblem{offset, "more problems follow, not listed"});
  }
}

Status Reader::Init() {
  if (data_.empty())
    return Status::Error(name_ + ": not an MCAP file (no magic): the file is empty");
  if (!HasMagicAt(data_, 0)) {
    return Status::Error(name_ +
                         ": not an MCAP file (no magic): it does not start with "
                         "0x89 \"MCAP0\\r\\n\"");
  }
  RawRecord header;
  const RecordRead read = ReadRecordAt(data_, kMagic.size(), &header);
  if (read != RecordRead::kOk) {
    // Magic and then nothing complete: a recording cut off in its first bytes.
    AddProblem(kMagic.size(), "file ends inside the Header record; nothing to recover");
    data_start_ = data_.size();
    return Status::Ok();
  }
  if (header.opcode != static_cast<std::uint8_t>(Opcode::kHeader) ||
      !ParseRecord(header.content, &header_)) {
    return Status::Error(name_ +
                         ": not an MCAP file: the magic is not followed by a Header record");
  }
  data_start_ = kMagic.size() + header.total_length();

  SummaryData summary;
  const bool footer_ok = LoadSummary(&summary);
  if (footer_ok && !summary.chunk_indexes.empty()) {
    UseSummary(std::move(summary));
    return Status::Ok();
  }
  // No index to go by: walk the data section. Anything the summary had (complete files
  // without chunks) is merged in; the data section's own records take precedence.
  Scan(footer_ok ? summary.data_end : data_.size());
  if (footer_ok) {
    schemas_.merge(summary.schemas);
    channels_.merge(summary.channels);
    statistics_ = summary.statistics;
  }
  return Status::Ok();
}

// Spec "Footer" and "Summary Section". Returns false, with a problem saying why, when the
// file has no usable Footer or its summary cannot be trusted.
bool Reader::LoadSummary(SummaryData* summary) {
  const std::uint64_t size = data_.size();
  if (size < data_start_ + kFooterRecordBytes + kMagic.size() ||
      !HasMagicAt(data_, size - kMagic.size())) {
    AddProblem(size,
               "no closing magic: the file was cut off (or is still being written); "
               "reading the data section record by record");
    return false;
  }
  const std::uint64_t footer_offset = size - kMagic.size() - kFooterRecordBytes;
  RawRecord record;
  Footer footer;
  if (ReadRecordAt(data_.first(size - kMagic.size()), footer_offset, &record) != RecordRead::kOk ||
      record.opcode != static_cast<std::uint8_t>(Opcode::kFooter) ||
      record.content.size() != kFooterContentBytes || !ParseRecord(record.content, &footer)) {
    AddProblem(footer_offset, "no Footer record before the closing magic");
    return false;
  }
  if (footer.summary_start == 0) {
    summary->data_end = footer_offset;
    return true;
  }
  const std::uint64_t summary_end =
      footer.summary_offset_start != 0 ? footer.summary_offset_start : footer_offset;
  if (footer.summary_start < data_start_ || footer.summary_start > footer_offset ||
      summary_end < footer.summary_start || summary_end > footer_offset) {
    AddProblem(footer_offset,
               "Footer points outside the file (summary_start " +
                   std::to_string(footer.summary_start) + ", summary_offset_start " +
                   std::to_string(footer.summary_offset_start) + ")");
    return false;
  }
  if (footer.summary_crc != 0) {
    // Spec: from the summary start up to and including Footer.summary_offset_start.
    const std::uint64_t covered = footer_offset + kRecordPrefixBytes + 16 - footer.summary_start;
    const std::uint32_t crc = Crc32Of(data_.subspan(footer.summary_start, covered));
    if (crc != footer.summary_crc) {
      AddProblem(footer.summary_start,
                 "summary CRC mismatch (computed " + Hex(crc) + ", Footer says " +
                     Hex(footer.summary_crc) + ")");
      return false;
    }
  }
  summary->has_summary = true;
  summary->data_end = footer.summary_start;
  return ParseSummaryRecords(footer.summary_start, summary_end, summary) &&
         ParseSummaryRecords(summary_end, footer_offset, nullptr) && CheckSummaryTargets(summary);
}

// Parses the records of [begin, end); with summary == nullptr (the Summary Offset section,
// which the reader does not need) it only checks that they are framed correctly.
bool Reader::ParseSummaryRecords(std::uint64_t begin, std::uint64_t end, SummaryData* summary) {
  const std::span<const std::uint8_t> region = data_.first(end);
  for (std::uint64_t offset = begin; offset < end;) {
    RawRecord r;
    if (ReadRecordAt(region, offset, &r) != RecordRead::kOk) {
      AddProblem(offset, "summary record runs past its section");
      return false;
    }
    offset += r.total_length();
    if (summary == nullptr) continue;
    bool parsed = true;
    switch (static_cast<Opcode>(r.opcode)) {
      case Opcode::kSchema: {
        Schema s;
        parsed = ParseRecord(r.content, &s);
        if (parsed && s.id != 0) summary->schemas.emplace(s.id, std::move(s));
        break;
      }
      case Opcode::kChannel: {
        Channel c;
        parsed = ParseRecord(r.content, &c);
        if (parsed) summary->channels.emplace(c.id, std::move(c));
        break;
      }
      case Opcode::kStatistics: {
        Statistics s;
        parsed = ParseRecord(r.content, &s);
        if (parsed && !summary->statistics) summary->statistics = std::move(s);
        break;
      }
      case Opcode::kChunkIndex: {
        ChunkIndex c;
        parsed = ParseRecord(r.content, &c);
        if (parsed) summary->chunk_indexes.push_back(std::move(c));
        break;
      }
      case Opcode::kMetadataIndex: {
        MetadataIndex m;
        parsed = ParseRecord(r.content, &m);
        if (parsed) summary->metadata_indexes.push_back(std::move(m));
        break;
      }
      default:  // Attachment Index and records unknown to this reader are not needed
        break;
    }
    if (!parsed) {
      AddProblem(r.offset, "malformed summary record (opcode " + Hex(r.opcode) + ")");
      return false;
    }
  }
  return true;
}

// Each Chunk Index and Metadata Index must point at a whole record of its kind inside the
// data section, and chunks must not overlap, before the reader relies on them.
bool Reader::CheckSummaryTargets(SummaryData* summary) {
  const std::span<const std::uint8_t> data_section = data_.first(summary->data_end);
  const auto points_at =
      [&](std::uint64_t offset, std::uint64_t length, Opcode opcode, RawRecord* r) {
        return offset >= data_start_ && ReadRecordAt(data_section, offset, r) == RecordRead::kOk &&
               r->opcode == static_cast<std::uint8_t>(opcode) && r->total_length() == length;
      };
  std::vector<ChunkIndex>& chunks = summary->chunk_indexes;
  std::sort(chunks.begin(), chunks.end(), [](const ChunkIndex& a, const ChunkIndex& b) {
    return a.chunk_start_offset < b.chunk_start_offset;
  });
  std::uint64_t previous_end = 0;
  for (const ChunkIndex& c : chunks) {
    RawRecord r;
    if (!points_at(c.chunk_start_offset, c.chunk_length, Opcode::kChunk, &r) ||
        c.chunk_start_offset < previous_end) {
      AddProblem(c.chunk_start_offset, "Chunk Index does not point at a Chunk record");
      return false;
    }
    previous_end = c.chunk_start_offset + c.chunk_length;
  }
  for (const MetadataIndex& m : summary->metadata_indexes) {
    RawRecord r;
    Metadata metadata;
    if (!points_at(m.offset, m.length, Opcode::kMetadata, &r) ||
        !ParseRecord(r.content, &metadata)) {
      AddProblem(m.offset, "Metadata Index does not point at a Metadata record");
      return false;
    }
    summary->metadata.push_back(std::move(metadata));
  }
  return true;
}

void Reader::UseSummary(SummaryData summary) {
  indexed_ = true;
  schemas_ = std::move(summary.schemas);
  channels_ = std::move(summary.channels);
  statistics_ = std::move(summary.statistics);
  metadata_ = std::move(summary.metadata);
  chunk_indexes_ = std::move(summary.chunk_indexes);
  items_.reserve(chunk_indexes_.size());
  for (const ChunkIndex& c : chunk_indexes_) {
    items_.push_back(DataItem{c.chunk_start_offset, c.chunk_start_offset + c.chunk_length, true});
  }
}

// Spec "Data Section": walks [data_start_, end) until DataEnd. A record cut off or one with
// opcode 0 ends the walk (its length cannot be trusted, so nothing after it can be found); a
// known record with malformed content is reported and stepped over (its length is sound).
void Reader::Scan(std::uint64_t end) {
  const std::span<const std::uint8_t> region = data_.first(end);
  std::optional<DataItem> run;  // consecutive records holding loose Message records
  const auto close_run = [&] {
    if (run) items_.push_back(*run);
    run.reset();
  };
  for (std::uint64_t offset = data_start_; offset < end;) {
    RawRecord r;
    if (ReadRecordAt(region, offset, &r) != RecordRead::kOk) {
      AddProblem(offset,
                 "file ends inside a record (opcode " + Hex(data_[offset]) + ", " +
                     std::to_string(end - offset) +
                     " bytes left): it and anything "
                     "after it are lost");
      break;
    }
    if (r.opcode == 0) {
      AddProblem(offset, "invalid opcode 0x00: the rest of the data section is unreadable");
      break;
    }
    const Opcode opcode = static_cast<Opcode>(r.opcode);
    if (opcode == Opcode::kDataEnd || opcode == Opcode::kFooter) break;
    bool parsed = true;
    switch (opcode) {
      case Opcode::kSchema: {
        Schema s;
        parsed = ParseRecord(r.content, &s);
        if (parsed && s.id != 0) schemas_.emplace(s.id, std::move(s));
        break;
      }
      case Opcode::kChannel: {
        Channel c;
        parsed = ParseRecord(r.content, &c);
        if (parsed) channels_.emplace(c.id, std::move(c));
        break;
      }
      case Opcode::kMetadata: {
        Metadata m;
        parsed = ParseRecord(r.content, &m);
        if (parsed) metadata_.push_back(std::move(m));
        break;
      }
      case Opcode::kChunk:
        close_run();
        ScanChunk(r);
        break;
      case Opcode::kMessage:
        if (!run) run = DataItem{offset, offset, false};
        run->end = offset + r.total_length();
        break;
      default:  // Message Index, Attachment, private and unknown records
        break;
    }
    if (!parsed) AddProblem(offset, "malformed record (opcode " + Hex(r.opcode) + ") skipped");
    offset += r.total_length();
  }
  close_run();
}

void Reader::ScanChunk(const RawRecord& r) {
  Chunk chunk;
  if (!ParseRecord(r.content, &chunk)) {
    AddProblem(r.offset, "malformed Chunk record skipped");
    return;
  }
  ChunkIndex index;
  index.message_start_time_ns = chunk.message_start_time_ns;
  index.message_end_time_ns = chunk.message_end_time_ns;
  index.chunk_start_offset = r.offset;
  index.chunk_length = r.total_length();
  index.compression = chunk.compression;
  index.compressed_size = chunk.records.size();
  index.uncompressed_size = chunk.uncompressed_size;
  chunk_indexes_.push_back(std::move(index));
  items_.push_back(DataItem{r.offset, r.offset + r.total_length(), true});
}

}  // namespace lvt::mcap
