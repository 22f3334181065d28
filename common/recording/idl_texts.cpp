#include "recording/idl_texts.h"

namespace lvt::recording {

std::string_view SelfContainedIdlFor(std::string_view type_name) {
  // "lvt::CameraFrame" and "CameraFrame" name the same struct: every topic type is in module lvt.
  const std::size_t colon = type_name.rfind(':');
  const std::string_view name =
      colon == std::string_view::npos ? type_name : type_name.substr(colon + 1);
  if (name.empty()) return {};
  for (const IdlText& idl : IdlTexts()) {
    std::string_view rest = idl.structs;
    while (!rest.empty()) {
      const std::size_t comma = rest.find(',');
      if (rest.substr(0, comma) == name) return idl.text;
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
  }
  return {};
}

}  // namespace lvt::recording
