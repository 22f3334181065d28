// One child process: the project's only fork/exec. `lvt up`'s supervisor, `lvt demo`, the
// tests that run real processes and the benchmarks all start their children through it, so
// the details that are easy to get wrong live in one place: everything the child needs is
// prepared before fork() (after it only async-signal-safe calls are made), the parent's
// blocked signals and handlers do not leak into the child, output goes to a pipe, a file or
// the parent's own streams, and a child that outlives its owner is killed and reaped.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>
#include <regex>
#include <string>
#include <vector>

namespace lvt::runtime {

struct SubprocessOptions {
  enum class Output {
    kPipe,          // stdout and stderr into one pipe, read with Pump() / output()
    kAppendToFile,  // stdout and stderr appended to output_file (nobody has to drain it)
    kInherit,       // the parent's own stdout and stderr
  };
  Output output = Output::kPipe;
  // kPipe: stderr into the pipe too (false: stderr stays the parent's, e.g. to parse a
  // command's stdout alone).
  bool capture_stderr = true;
  std::filesystem::path output_file = {};  // kAppendToFile
  bool truncate_output_file = false;       // kAppendToFile: start the file empty
  // Own process group (setpgid): Signal() then reaches everything the child spawns, and a
  // terminal's Ctrl-C reaches only the parent.
  bool own_process_group = false;
  // SIGTERM to the child when the parent dies without stopping it (PR_SET_PDEATHSIG).
  bool terminate_with_parent = false;
  // Environment changes on top of the parent's environment.
  std::map<std::string, std::string> set_env = {};
  std::vector<std::string> unset_env = {};
  // JOURNAL_STREAM=<device>:<inode> of the child's stderr, as systemd sets it when stderr is
  // connected to the journal (services then log in the journal's format).
  bool journal_stream = false;
  // The destructor SIGKILLs a child still running (its group with own_process_group) and
  // reaps it, so a failing test or an exception leaves no orphan.
  bool kill_on_destruction = true;
};

// Exit code of a waitpid() status: the code, or 128 + signal as a shell reports it.
int ExitCodeOf(int wait_status);

class Subprocess {
 public:
  Subprocess() = default;
  // Starts argv[0] (a path) with argv[1..]; started() says whether it worked, error() why not.
  explicit Subprocess(const std::vector<std::string>& argv, SubprocessOptions options = {});
  ~Subprocess();
  Subprocess(Subprocess&& other) noexcept;
  Subprocess& operator=(Subprocess&& other) noexcept;
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  bool started() const { return pid_ > 0; }
  const std::string& error() const { return error_; }
  pid_t pid() const { return pid_; }
  bool running() const { return pid_ > 0 && !exit_code_; }
  // The exit code (ExitCodeOf) once the child has been waited for.
  std::optional<int> exit_code() const { return exit_code_; }

  // kPipe: the non-blocking read end, for callers that poll many children at once; -1 after
  // EOF or for the other output modes.
  int output_fd() const { return fd_; }
  // kPipe: reads what arrives within `timeout` into output(); false once the pipe is at EOF.
  bool Pump(std::chrono::milliseconds timeout);
  // Everything the child wrote so far (kPipe: what was pumped; kAppendToFile: what it
  // appended to the file since it started).
  const std::string& output();
  // Waits until output() from `from` on matches `pattern`; nullopt after `timeout` or once
  // the child has ended without it.
  std::optional<std::smatch> WaitForOutput(const std::regex& pattern,
                                           std::chrono::milliseconds timeout,
                                           std::size_t from = 0);
  // Waits until a whole output line equals `line`.
  bool WaitForLine(const std::string& line, std::chrono::milliseconds timeout);

  // Sends a signal (to the group with own_process_group); false when the child has ended.
  bool Signal(int signal_number) const;
  // Waits up to `timeout` for the child to end (pumping its output meanwhile); its exit
  // code, or nullopt while it still runs.
  std::optional<int> Wait(std::chrono::milliseconds timeout);
  int WaitToEnd();
  // SIGTERM, then SIGKILL after `grace`; the exit code.
  int Stop(std::chrono::milliseconds grace);
  // For a caller that reaps with waitpid(-1) itself (the supervisor): the child ended with
  // this waitpid() status.
  void Reaped(int wait_status);
  // kPipe, for a caller that forwards output as it comes (the supervisor): what was pumped
  // since the last call, removed from output().
  std::string TakeOutput();
  // Stops reading the pipe (grandchildren may hold it open after the child ended).
  void CloseOutput();
  // Leaves the child to run on after this object is gone.
  void Detach();

 private:
  void Reset();
  void ReadFileOutput();

  pid_t pid_ = -1;
  int fd_ = -1;
  bool own_group_ = false;
  bool kill_on_destruction_ = true;
  SubprocessOptions::Output mode_ = SubprocessOptions::Output::kPipe;
  std::filesystem::path file_;
  std::uintmax_t file_start_ = 0;
  std::string output_;
  std::string error_;
  std::optional<int> exit_code_;
};

// The running executable (/proc/self/exe), e.g. for `lvt` to start itself.
std::filesystem::path SelfExecutable();

}  // namespace lvt::runtime
