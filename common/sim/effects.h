// The virtual lab's error sources by name (docs/virtual-lab.md, "Effects"): each one can be
// switched off in a LabSpec to measure what it does, e.g. to the static map
// (`lvt demo --scenario static --without NAME`). Switching off sets the effect's sizes to
// zero (or removes its surfaces); nothing else of the lab changes.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "sim/spec.h"

namespace lvt::sim {

struct LabEffect {
  std::string name;     // e.g. "floor-reflections"
  std::string thesis;   // where the thesis describes it
  std::string summary;  // what it is, one line
  void (*switch_off)(LabSpec&) = nullptr;
};

// Every effect, in the order of docs/virtual-lab.md's table.
const std::vector<LabEffect>& LabEffects();

// Switches the named effect off; "all" switches every one off (the ideal lab: what is left
// is image noise and the encoder's repeatability). False for an unknown name.
bool SwitchOffEffect(LabSpec& spec, std::string_view name);

// "a, b, c" of every effect name, for help texts and errors.
std::string EffectNames();

// Empty for a known name (or "all"), else the error that names it and lists the known ones.
std::string UnknownEffectError(std::string_view name);

}  // namespace lvt::sim
