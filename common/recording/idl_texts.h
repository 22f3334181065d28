// The topic contract's IDL, embedded at build time and made self-contained (cmake/EmbedIdl.cmake
// inlines every #include), so a recording can carry the exact schema of each channel and be
// decoded without this project's tree (docs/recording.md "Schemas").
#pragma once

#include <string_view>
#include <vector>

namespace lvt::recording {

struct IdlText {
  std::string_view file;     // as in idl/, e.g. "lvt/camera.idl"
  std::string_view structs;  // the structs the file itself defines, comma-separated
  std::string_view text;     // the file with its includes inlined
};

// Every IDL file of idl/CMakeLists.txt's LVT_IDL_FILES, in that order (generated source).
const std::vector<IdlText>& IdlTexts();

// The self-contained text that defines `type_name` ("lvt::CameraFrame" or "CameraFrame"):
// the text of the file that itself defines that struct. Empty when no file defines it.
std::string_view SelfContainedIdlFor(std::string_view type_name);

}  // namespace lvt::recording
