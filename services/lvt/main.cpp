// lvt: the command-line tool of Large Volume TRACK. Every subcommand registers itself from
// its own cmd_*.cpp (command_registry.h); this file only parses and dispatches.
#include <algorithm>
#include <exception>
#include <iostream>

#include "command_registry.h"

namespace lvt::cli {
std::vector<CommandEntry>& CommandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}
}  // namespace lvt::cli

int main(int argc, char** argv) {
  CLI::App app{"lvt: Large Volume TRACK tools (see docs/ and README.md)"};
  app.require_subcommand(1);
  auto& registry = lvt::cli::CommandRegistry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) {
    return a.name < b.name;
  });
  std::vector<std::pair<CLI::App*, std::function<int()>>> runners;
  for (auto& entry : registry) {
    CLI::App* sub = app.add_subcommand(entry.name);
    runners.emplace_back(sub, entry.setup(*sub));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  for (auto& [sub, run] : runners) {
    if (sub->parsed()) {
      try {
        return run();
      } catch (const std::exception& e) {
        std::cerr << "lvt " << sub->get_name() << ": error: " << e.what() << "\n";
        return 1;
      }
    }
  }
  return 1;
}
