// What the motion writers (c3d_writer, trc_writer, motion_csv) share and nobody else needs.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include "io/calibration_data.h"  // IoStatus

namespace lvt::io::internal {

// A file written through a temporary beside it ("<path>.tmp") and renamed into place by
// Commit, so that a reader never sees half an export and a failed export leaves no file. The
// caller appends to buffer() and calls Flush() now and then: an hour of 128 markers at 100 Hz
// is ~0.7 GB of C3D, too much to build in memory first. Every failure names the target path.
class StagedFile {
 public:
  explicit StagedFile(std::filesystem::path path);
  ~StagedFile();  // removes the temporary unless committed
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;

  IoStatus Open();
  std::string& buffer() { return buffer_; }
  // Writes the buffer out once it holds more than a few MiB (cheap to call per row).
  void Flush(bool force = false);
  IoStatus Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temporary_;
  std::ofstream out_;
  std::string buffer_;
  bool opened_ = false;
  bool committed_ = false;
};

}  // namespace lvt::io::internal
