// Raw TOML access for the few places that need it: the virtual lab reads [sim] (which the
// runtime never validates or interprets), and a service may walk its own [services.<name>]
// table. Everything else should use LabConfig and ServiceKeys (config/lab_config.h), which
// name the key in every error.
#pragma once

#include <toml++/toml.h>

#include <memory>

#include "config/lab_config.h"

namespace lvt::config {

// A table inside the parsed file. The whole document is kept (moved, never copied) because
// toml++ drops source positions on copy, and every error should name its line.
struct OpaqueTomlTable {
  std::shared_ptr<const toml::table> document;
  const toml::table* table = nullptr;  // points into *document
};

// The [sim] table as written in the file; an empty table when the file has no [sim].
const toml::table& SimTable(const LabConfig& lab);

// The whole [services.<name>] table; an empty table when the section is absent.
const toml::table& ServiceTable(const LabConfig& lab, std::string_view service);

}  // namespace lvt::config
