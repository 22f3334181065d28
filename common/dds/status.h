// Status: the result of a DDS operation, carrying Cyclone's dds_strretcode text so a log line
// or an error says what failed and why (STYLE: "DDS return codes become a status").
#pragma once

#include <dds/dds.h>

#include <stdexcept>
#include <string>
#include <string_view>

namespace lvt::dds {

class Status {
 public:
  Status() = default;  // OK
  static Status Ok() { return {}; }
  // From a Cyclone return code (negative = error); `what` names the operation and topic,
  // e.g. "dds_write(CameraFrame)".
  static Status FromReturn(dds_return_t rc, std::string_view what);
  // An error detected by this layer itself (e.g. a string longer than its IDL bound).
  static Status Error(dds_return_t code, std::string message);

  bool ok() const { return code_ >= 0; }
  explicit operator bool() const { return ok(); }
  dds_return_t code() const { return code_; }
  // "dds_write(CameraFrame): Bad Parameter (...)"; empty when ok.
  const std::string& message() const { return message_; }

 private:
  Status(dds_return_t code, std::string message) : code_(code), message_(std::move(message)) {}
  dds_return_t code_ = DDS_RETCODE_OK;
  std::string message_;
};

// Thrown only by constructors (participant/topic/reader/writer creation happens at service
// start, where refusing to run is the right response); operations on live entities return
// Status instead so no exception crosses a service loop.
class Error : public std::runtime_error {
 public:
  explicit Error(Status status)
      : std::runtime_error(status.message()), status_(std::move(status)) {}
  const Status& status() const { return status_; }

 private:
  Status status_;
};

// Throws Error when rc < 0; returns rc otherwise (entity handles are positive).
dds_return_t ThrowIfError(dds_return_t rc, std::string_view what);

}  // namespace lvt::dds
