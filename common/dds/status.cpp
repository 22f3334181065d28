#include "dds/status.h"

namespace lvt::dds {

Status Status::FromReturn(dds_return_t rc, std::string_view what) {
  if (rc >= 0) return Ok();
  std::string message(what);
  message += ": ";
  message += dds_strretcode(rc);
  if (rc == DDS_RETCODE_BAD_PARAMETER) {
    // The most common cause on a write is a sequence longer than its IDL bound; say so,
    // because Cyclone's text alone does not.
    message += " (invalid argument, or a sequence/string exceeds its IDL bound)";
  }
  return Status(rc, std::move(message));
}

Status Status::Error(dds_return_t code, std::string message) {
  return Status(code < 0 ? code : DDS_RETCODE_ERROR, std::move(message));
}

dds_return_t ThrowIfError(dds_return_t rc, std::string_view what) {
  if (rc < 0) throw lvt::dds::Error(Status::FromReturn(rc, what));
  return rc;
}

}  // namespace lvt::dds
