// Child processes of the `lvt` tool: `lvt demo` runs the researcher's own commands (lvt sim,
// lvt calib, lvt up) as children of itself, so the demo exercises exactly what a user types.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace lvt::cli {

// The running `lvt` executable (/proc/self/exe).
std::string SelfExecutable();

// Starts `executable args...` with stdout/stderr to `log_file` (appended; empty: inherited).
// Returns the pid, or -1 with `error` set.
pid_t StartChild(const std::string& executable,
                 const std::vector<std::string>& args,
                 const std::string& log_file,
                 std::string& error);

// Waits for the child; returns its exit code (128 + signal when killed).
int WaitChild(pid_t pid);

// SIGTERM, then SIGKILL after `grace`; returns the exit code.
int StopChild(pid_t pid, std::chrono::milliseconds grace);

// Runs to completion; returns the exit code (or -1 when it could not start, `error` set).
int RunChild(const std::string& executable,
             const std::vector<std::string>& args,
             const std::string& log_file,
             std::string& error);

}  // namespace lvt::cli
