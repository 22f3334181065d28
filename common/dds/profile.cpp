#include "dds/profile.h"

#include <cstdlib>

#ifndef LVT_SOURCE_DIR
#error "LVT_SOURCE_DIR must be defined by common/dds/CMakeLists.txt"
#endif

namespace lvt::dds {

std::string LoopbackProfileUri() {
  return "file://" LVT_SOURCE_DIR "/deploy/cyclonedds/loopback.xml";
}

std::string ChooseProfile(const std::string& lab_profile_uri) {
  const char* env = std::getenv("CYCLONEDDS_URI");
  if (env != nullptr && env[0] != '\0') return {};
  return lab_profile_uri.empty() ? LoopbackProfileUri() : lab_profile_uri;
}

}  // namespace lvt::dds
