// The folder of the running `lvt` executable: where `lvt up` and `lvt check-config` look for
// the service executables first (they are built side by side into build/bin).
#pragma once

#include <filesystem>
#include <system_error>

namespace lvt::cli {

inline std::filesystem::path OwnFolder() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : self.parent_path();
}

}  // namespace lvt::cli
