// `--without EFFECT,...` of the commands that run the virtual lab offline (lvt demo --scenario
// static, lvt sim calibration-data): the names of sim/effects.h, or "all".
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "sim/effects.h"

namespace lvt {

inline CLI::Option* AddWithoutEffectsOption(CLI::App& app,
                                            std::vector<std::string>& effects,
                                            const std::string& what) {
  return app
      .add_option("--without",
                  effects,
                  what +
                      "switch these effects of the virtual lab off (comma list, or all; "
                      "docs/virtual-lab.md): " +
                      sim::EffectNames())
      ->delimiter(',')
      ->check(CLI::Validator([](std::string& name) { return sim::UnknownEffectError(name); },
                             "EFFECT"));
}

}  // namespace lvt
