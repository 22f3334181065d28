// Raw TOML access for the few places that need it: the virtual lab reads [sim] (which the
// runtime never validates or interprets), and a service may walk its own [services.<name>]
// table. Everything else should use LabConfig and ServiceKeys (config/lab_config.h), which
// name the key in every error.
#pragma once

#include <toml++/toml.h>

#include "config/lab_config.h"

namespace lvt::config {

struct OpaqueTomlTable {
  toml::table table;
};

// The [sim] table as written in the file; an empty table when the file has no [sim].
const toml::table& SimTable(const LabConfig& lab);

// The whole [services.<name>] table; an empty table when the section is absent.
const toml::table& ServiceTable(const LabConfig& lab, std::string_view service);

}  // namespace lvt::config
