// `lvt version`: the version this tool was built from.
#include <iostream>

#include "command_registry.h"

#ifndef LVT_VERSION
#define LVT_VERSION "0.1.0"
#endif

LVT_REGISTER_COMMAND(version, [](CLI::App& app) {
  app.description("print the version of the Large Volume TRACK tools");
  return [] {
    std::cout << "lvt " << LVT_VERSION << "\n";
    return 0;
  };
});
