#include "mcap/repair.h"

#include <map>
#include <system_error>
#include <utility>

namespace lvt::mcap {
namespace {

// Copies definitions into the writer, remembering how ids map.
class Copier {
 public:
  explicit Copier(Writer* writer) : writer_(writer) {}

  bool AddSchema(const Schema& s) {
    const std::uint16_t id = writer_->AddSchema(s.name, s.encoding, s.data);
    if (id == 0) return false;
    schema_ids_[s.id] = id;
    return true;
  }
  // A channel whose schema is unknown is kept without a schema rather than lost.
  bool AddChannel(const Channel& c) {
    const auto schema = schema_ids_.find(c.schema_id);
    const std::uint16_t schema_id = schema != schema_ids_.end() ? schema->second : 0;
    const std::uint16_t id =
        writer_->AddChannel(schema_id, c.topic, c.message_encoding, c.metadata);
    if (id == 0) return false;
    channel_ids_[c.id] = id;
    return true;
  }
  std::uint32_t schema_count() const { return static_cast<std::uint32_t>(schema_ids_.size()); }
  std::uint32_t channel_count() const { return static_cast<std::uint32_t>(channel_ids_.size()); }
  std::uint16_t ChannelId(std::uint16_t input_id) const {
    const auto it = channel_ids_.find(input_id);
    return it != channel_ids_.end() ? it->second : 0;
  }

 private:
  Writer* writer_;
  std::map<std::uint16_t, std::uint16_t> schema_ids_;
  std::map<std::uint16_t, std::uint16_t> channel_ids_;
};

Status CopyAll(const Reader& reader, Writer* writer, RepairReport* report) {
  Copier copier(writer);
  for (const auto& [id, schema] : reader.schemas()) {
    if (!copier.AddSchema(schema)) return writer->status();
  }
  for (const auto& [id, channel] : reader.channels()) {
    if (!copier.AddChannel(channel)) return writer->status();
  }
  for (const Metadata& m : reader.metadata()) {
    if (Status s = writer->WriteMetadata(m.name, m.metadata); !s.ok) return s;
  }
  Status write_status = Status::Ok();
  RecordVisitor visitor;
  visitor.on_schema = [&](const Schema& s) {
    if (write_status.ok && !copier.AddSchema(s)) write_status = writer->status();
  };
  visitor.on_channel = [&](const Channel& c) {
    if (write_status.ok && !copier.AddChannel(c)) write_status = writer->status();
  };
  visitor.on_message = [&](const Channel& channel, const MessageView& m) {
    write_status = writer->WriteMessage(
        copier.ChannelId(channel.id), m.sequence, m.log_time_ns, m.publish_time_ns, m.data);
    return write_status.ok;
  };
  IterationReport iteration;
  (void)reader.ForEachRecord(visitor, &iteration);  // its problems go to the report
  report->schemas = copier.schema_count();
  report->channels = copier.channel_count();
  report->metadata = static_cast<std::uint32_t>(reader.metadata().size());
  report->chunks_skipped = iteration.chunks_skipped;
  report->messages_skipped = iteration.messages_skipped;
  report->problems.insert(report->problems.end(),
                          std::make_move_iterator(iteration.problems.begin()),
                          std::make_move_iterator(iteration.problems.end()));
  if (!write_status.ok) return write_status;
  return writer->Close();
}

}  // namespace

Status Repair(const std::filesystem::path& in,
              const std::filesystem::path& out,
              RepairReport* report,
              WriterOptions options) {
  RepairReport local;
  RepairReport& r = report != nullptr ? *report : local;
  r = RepairReport{};
  Status status;
  const std::unique_ptr<Reader> reader = Reader::Open(in, &status);
  if (!reader) return status;
  std::error_code ec;
  if (std::filesystem::equivalent(in, out, ec)) {
    return Status::Error(out.string() + ": the repaired file must not replace its input");
  }
  r.input_recovered = reader->recovered();
  r.problems = reader->problems();

  options.profile = reader->header().profile;
  std::unique_ptr<Writer> writer = Writer::Open(out, std::move(options), &status);
  if (!writer) return status;
  status = CopyAll(*reader, writer.get(), &r);
  r.messages = writer->message_count();
  if (!status.ok) {
    writer.reset();
    std::filesystem::remove(out, ec);
    return status;
  }
  return Status::Ok();
}

}  // namespace lvt::mcap
