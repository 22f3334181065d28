// The `lvt` command-line tool is one executable whose subcommands live in their own
// translation units (cmd_*.cpp) and register themselves here, so adding a command does
// not touch main.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <algorithm>
#include <functional>
#include <string>
#include <vector>

namespace lvt::cli {

// Adds the subcommand to `app` and returns a function run when it was chosen; that function
// returns the process exit code.
using CommandSetup = std::function<std::function<int()>(CLI::App& app)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

std::vector<CommandEntry>& CommandRegistry();

struct RegisterCommand {
  // The macro's identifier spells '-' as '_': check_config registers `lvt check-config`.
  RegisterCommand(std::string name, CommandSetup setup) {
    std::replace(name.begin(), name.end(), '_', '-');
    CommandRegistry().push_back({std::move(name), std::move(setup)});
  }
};

}  // namespace lvt::cli

// Use once per cmd_*.cpp at namespace scope:
//   LVT_REGISTER_COMMAND(triangulate, [](CLI::App& app) { ...; return [=] { return 0; }; });
#define LVT_REGISTER_COMMAND(name, setup) \
  static const ::lvt::cli::RegisterCommand lvt_register_command_##name(#name, setup)
