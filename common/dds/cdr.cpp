#include "dds/cdr.h"

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_sertype.h>

#include <cstring>

namespace lvt::dds {
namespace {

// Encapsulation identifiers (RTPS 9.4.2.12 / XTypes 7.6.3.1.2), low byte on the wire after a
// zero byte; the little-endian variant is the big-endian one + 1.
constexpr uint8_t kCdrBe = 0x00, kPlCdrBe = 0x02, kCdr2Be = 0x06, kDCdr2Be = 0x08, kPlCdr2Be = 0x0a;

bool HostIsLittleEndian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

}  // namespace

Status EncodeCdr(const void* sample,
                 const dds_topic_descriptor_t& descriptor,
                 std::vector<uint8_t>& out) {
  out.clear();
  const uint16_t xcdr = dds_stream_minimum_xcdr_version(descriptor.m_ops);
  enum ddsi_sertype_extensibility ext = DDSI_SERTYPE_EXT_FINAL;
  (void)dds_stream_extensibility(descriptor.m_ops, &ext);
  uint8_t id;
  if (xcdr == 1) {
    id = ext == DDSI_SERTYPE_EXT_MUTABLE ? kPlCdrBe : kCdrBe;
  } else {
    id = ext == DDSI_SERTYPE_EXT_MUTABLE      ? kPlCdr2Be
         : ext == DDSI_SERTYPE_EXT_APPENDABLE ? kDCdr2Be
                                              : kCdr2Be;
  }
  if (HostIsLittleEndian()) id = static_cast<uint8_t>(id + 1);  // dds_stream_write is native order

  dds_ostream_t os;
  dds_ostream_init(&os, 0, xcdr);
  if (dds_stream_write(&os, static_cast<const char*>(sample), descriptor.m_ops) == nullptr) {
    // Cyclone releases the stream's buffer itself on this path (finishing it again would
    // free it twice).
    return Status::Error(DDS_RETCODE_BAD_PARAMETER,
                         std::string("EncodeCdr(") + descriptor.m_typename +
                             "): sample violates its type (a sequence exceeds its IDL bound?)");
  }
  const uint32_t body = os.m_index;
  const uint32_t pad = (4 - body % 4) % 4;
  out.assign(4 + body + pad, 0);
  out[1] = id;
  out[3] = static_cast<uint8_t>(pad);  // options: padding count, as Cyclone records it
  std::memcpy(out.data() + 4, os.m_buffer, body);
  dds_ostream_fini(&os);
  return Status::Ok();
}

Status DecodeCdr(std::span<const uint8_t> cdr,
                 void* sample,
                 const dds_topic_descriptor_t& descriptor) {
  if (cdr.size() < 4)
    return Status::Error(DDS_RETCODE_BAD_PARAMETER,
                         "DecodeCdr: shorter than the encapsulation header");
  if (cdr[0] != 0 || cdr[1] > 0x0b) {
    return Status::Error(DDS_RETCODE_BAD_PARAMETER, "DecodeCdr: unknown encapsulation identifier");
  }
  const uint8_t id = cdr[1];
  const bool little = (id & 1) != 0;
  const uint8_t base = static_cast<uint8_t>(id & ~1u);
  uint32_t xcdr;
  if (base == kCdrBe || base == kPlCdrBe) {
    xcdr = 1;
  } else if (base == kCdr2Be || base == kDCdr2Be || base == kPlCdr2Be) {
    xcdr = 2;
  } else {
    return Status::Error(DDS_RETCODE_BAD_PARAMETER,
                         "DecodeCdr: unsupported encapsulation identifier");
  }
  const uint32_t pad = cdr[3] & 3u;
  if (cdr.size() - 4 < pad)
    return Status::Error(DDS_RETCODE_BAD_PARAMETER, "DecodeCdr: padding longer than body");
  const uint32_t body = static_cast<uint32_t>(cdr.size() - 4 - pad);
  // Normalise a private copy: it checks every length and bound against the type and swaps
  // to native byte order, so the reader below can trust the buffer.
  std::vector<char> buffer(cdr.begin() + 4, cdr.begin() + 4 + body);
  uint32_t offset = 0;
  const bool swap = little != HostIsLittleEndian();
  if (dds_stream_normalize_data(buffer.data(), &offset, body, swap, xcdr, descriptor.m_ops) ==
      nullptr) {
    return Status::Error(
        DDS_RETCODE_BAD_PARAMETER,
        std::string("DecodeCdr(") + descriptor.m_typename +
            "): bytes do not form a valid sample (truncated, or a bound exceeded)");
  }
  dds_istream_t is;
  dds_istream_init(&is, body, buffer.data(), xcdr);
  dds_stream_read(&is, static_cast<char*>(sample), descriptor.m_ops);
  dds_istream_fini(&is);
  return Status::Ok();
}

}  // namespace lvt::dds
