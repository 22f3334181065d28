// Reading the virtual lab's truth from a lab config. Kept apart from spec.h so that only the
// few translation units that parse pay for toml++.
#pragma once

#include <filesystem>
#include <string_view>

#include "config/lab_config.h"
#include "sim/spec.h"

namespace lvt::sim {

// The virtual lab of a checked lab config: [lab] name, the [[unit]]s (camera, frame rate,
// encoder counts) and [[body]]s as LabConfig read them, and the [sim] table, read with
// config::TableReader: missing keys take the defaults of spec.h; a key of the wrong type or
// out of its range, and a key nobody reads (a typo), is an error naming it and its line.
// Every [[unit]] needs a [[sim.unit]] of the same id (the as-built truth of that unit).
LabSpecResult LabSpecFromConfig(const config::LabConfig& lab, const SpecOverrides& overrides = {});

// The same from the text of a lab config (parsed and checked first); `folder` resolves its
// relative paths.
LabSpecResult LabSpecFromTomlText(std::string_view text,
                                  std::string_view source_name,
                                  const std::filesystem::path& folder = ".",
                                  const SpecOverrides& overrides = {});

}  // namespace lvt::sim
