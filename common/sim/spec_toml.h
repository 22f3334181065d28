// Reading the virtual lab's truth from a lab config (TOML). Kept apart from spec.h so that
// only the few translation units that parse pay for toml++.
#pragma once

#include <toml++/toml.h>

#include <string_view>

#include "sim/spec.h"

namespace lvt::sim {

// Reads [lab].name, [[unit]] (id, camera, frame_rate_hz, mirror_drive.encoder_counts_per_rev),
// [[body]] and the whole [sim] table of a lab config. Missing [sim] keys take the defaults of
// spec.h; a present key of the wrong type or out of range is an error naming it, e.g.
// "sim.unit[1].gamma_deg: expected a number". Every [[unit]] needs a [[sim.unit]] of the same
// id (the as-built truth of that unit).
LabSpecResult LabSpecFromToml(const toml::table& root);
LabSpecResult LabSpecFromTomlText(std::string_view text, std::string_view source_name);

}  // namespace lvt::sim
