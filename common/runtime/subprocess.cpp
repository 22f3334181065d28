#include "runtime/subprocess.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <thread>

extern char** environ;

namespace lvt::runtime {
namespace {

using Clock = std::chrono::steady_clock;

// The child's environment: the parent's, less what is unset or replaced, plus the additions.
std::vector<std::string> ChildEnvironment(const SubprocessOptions& options,
                                          const std::string& journal_stream) {
  std::set<std::string> drop(options.unset_env.begin(), options.unset_env.end());
  for (const auto& [key, value] : options.set_env) drop.insert(key);
  if (!journal_stream.empty()) drop.insert("JOURNAL_STREAM");
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry = *e;
    const std::string key = entry.substr(0, entry.find('='));
    if (!drop.count(key)) env.push_back(entry);
  }
  for (const auto& [key, value] : options.set_env) env.push_back(key + "=" + value);
  if (!journal_stream.empty()) env.push_back("JOURNAL_STREAM=" + journal_stream);
  return env;
}

std::vector<char*> Pointers(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

}  // namespace

int ExitCodeOf(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return -1;
}

std::filesystem::path SelfExecutable() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path("lvt") : self;
}

Subprocess::Subprocess(const std::vector<std::string>& argv, SubprocessOptions options)
    : own_group_(options.own_process_group),
      kill_on_destruction_(options.kill_on_destruction),
      mode_(options.output),
      file_(options.output_file) {
  if (argv.empty()) {
    error_ = "no program to start";
    return;
  }
  // Everything is prepared before fork().
  int out_fd = -1;
  int pipe_fds[2] = {-1, -1};
  switch (options.output) {
    case SubprocessOptions::Output::kPipe:
      if (pipe2(pipe_fds, O_CLOEXEC) != 0) {
        error_ = std::string("pipe: ") + std::strerror(errno);
        return;
      }
      out_fd = pipe_fds[1];
      break;
    case SubprocessOptions::Output::kAppendToFile: {
      const int flags =
          O_WRONLY | O_CREAT | O_CLOEXEC | (options.truncate_output_file ? O_TRUNC : O_APPEND);
      out_fd = ::open(options.output_file.c_str(), flags, 0644);
      if (out_fd < 0) {
        error_ = options.output_file.string() + ": " + std::strerror(errno);
        return;
      }
      struct stat info {};
      if (fstat(out_fd, &info) == 0) file_start_ = static_cast<std::uintmax_t>(info.st_size);
      break;
    }
    case SubprocessOptions::Output::kInherit:
      break;
  }
  std::string journal_stream;
  if (options.journal_stream) {
    struct stat info {};
    if (fstat(out_fd >= 0 ? out_fd : STDERR_FILENO, &info) == 0) {
      journal_stream = std::to_string(info.st_dev) + ":" + std::to_string(info.st_ino);
    }
  }
  std::vector<std::string> args = argv;
  std::vector<std::string> env = ChildEnvironment(options, journal_stream);
  const std::vector<char*> arg_pointers = Pointers(args);
  const std::vector<char*> env_pointers = Pointers(env);
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t parent = getpid();
  sigset_t no_signals;
  sigemptyset(&no_signals);
  const bool own_group = options.own_process_group;
  const bool merge_stderr =
      options.output != SubprocessOptions::Output::kPipe || options.capture_stderr;
  const bool with_parent = options.terminate_with_parent;

  const pid_t pid = fork();
  if (pid == 0) {
    if (own_group) setpgid(0, 0);
    if (with_parent) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      // The parent may have died before the prctl: then nobody would send the signal.
      if (getppid() != parent) _exit(127);
    }
    if (out_fd >= 0) {
      dup2(out_fd, STDOUT_FILENO);
      if (merge_stderr) dup2(out_fd, STDERR_FILENO);
    }
    if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    // Handlers become defaults at exec anyway, but ignored signals and the blocked mask
    // survive it: a parent that blocks SIGTERM for a signalfd must not pass that on.
    struct sigaction default_action {};
    default_action.sa_handler = SIG_DFL;
    for (const int s : {SIGTERM, SIGINT, SIGHUP, SIGCHLD, SIGPIPE, SIGQUIT, SIGUSR1, SIGUSR2}) {
      sigaction(s, &default_action, nullptr);
    }
    sigprocmask(SIG_SETMASK, &no_signals, nullptr);
    execve(arg_pointers[0], arg_pointers.data(), env_pointers.data());
    const char message[] = "exec failed: ";
    [[maybe_unused]] ssize_t n = write(STDERR_FILENO, message, sizeof(message) - 1);
    n = write(STDERR_FILENO, arg_pointers[0], std::strlen(arg_pointers[0]));
    n = write(STDERR_FILENO, "\n", 1);
    _exit(127);
  }
  if (null_fd >= 0) ::close(null_fd);
  if (options.output != SubprocessOptions::Output::kInherit) ::close(out_fd);
  if (pid < 0) {
    error_ = std::string("fork: ") + std::strerror(errno);
    if (pipe_fds[0] >= 0) ::close(pipe_fds[0]);
    return;
  }
  // Also in the parent, so a Signal() right after the fork cannot miss the group.
  if (own_group) setpgid(pid, pid);
  pid_ = pid;
  if (pipe_fds[0] >= 0) {
    fd_ = pipe_fds[0];
    fcntl(fd_, F_SETFL, O_NONBLOCK);
  }
}

Subprocess::~Subprocess() { Reset(); }

Subprocess::Subprocess(Subprocess&& other) noexcept { *this = std::move(other); }

Subprocess& Subprocess::operator=(Subprocess&& other) noexcept {
  if (this == &other) return *this;
  Reset();
  pid_ = other.pid_;
  fd_ = other.fd_;
  own_group_ = other.own_group_;
  kill_on_destruction_ = other.kill_on_destruction_;
  mode_ = other.mode_;
  file_ = std::move(other.file_);
  file_start_ = other.file_start_;
  output_ = std::move(other.output_);
  error_ = std::move(other.error_);
  exit_code_ = other.exit_code_;
  other.pid_ = -1;
  other.fd_ = -1;
  other.exit_code_.reset();
  return *this;
}

void Subprocess::Reset() {
  if (running() && kill_on_destruction_) {
    ::kill(own_group_ ? -pid_ : pid_, SIGKILL);
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
  }
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  pid_ = -1;
  exit_code_.reset();
}

bool Subprocess::Pump(std::chrono::milliseconds timeout) {
  if (fd_ < 0) return false;
  pollfd p{fd_, POLLIN, 0};
  if (poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return true;
  char buffer[4096];
  for (;;) {
    const ssize_t n = read(fd_, buffer, sizeof(buffer));
    if (n > 0) {
      output_.append(buffer, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) {
      ::close(fd_);
      fd_ = -1;
      return false;
    }
    return errno == EAGAIN || errno == EINTR;
  }
}

void Subprocess::ReadFileOutput() {
  std::ifstream in(file_, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(file_start_));
  output_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

const std::string& Subprocess::output() {
  if (mode_ == SubprocessOptions::Output::kAppendToFile) ReadFileOutput();
  return output_;
}

std::optional<std::smatch> Subprocess::WaitForOutput(const std::regex& pattern,
                                                     std::chrono::milliseconds timeout,
                                                     std::size_t from) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    if (running()) Wait(std::chrono::milliseconds(0));
    // Nothing more can come once the child has ended and its output is drained.
    const bool ended = exit_code_.has_value() && fd_ < 0;
    const std::string& text = output();
    std::smatch match;
    if (from <= text.size() &&
        std::regex_search(
            text.cbegin() + static_cast<std::ptrdiff_t>(from), text.cend(), match, pattern)) {
      return match;
    }
    if (ended || Clock::now() >= deadline) return std::nullopt;
    if (fd_ >= 0) {
      Pump(std::chrono::milliseconds(20));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

bool Subprocess::WaitForLine(const std::string& line, std::chrono::milliseconds timeout) {
  // A whole line: after a newline (or at the start) and before one.
  std::string escaped;
  for (const char c : line) {
    if (std::strchr(R"(\^$.|?*+()[]{}/)", c) != nullptr) escaped += '\\';
    escaped += c;
  }
  return WaitForOutput(std::regex("(^|\n)" + escaped + "\r?\n"), timeout).has_value();
}

bool Subprocess::Signal(int signal_number) const {
  if (!running()) return false;
  return ::kill(own_group_ ? -pid_ : pid_, signal_number) == 0;
}

std::optional<int> Subprocess::Wait(std::chrono::milliseconds timeout) {
  if (exit_code_) return exit_code_;
  if (pid_ <= 0) return std::nullopt;
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      Reaped(status);
      // What the child wrote before it ended is in the pipe still (grandchildren holding
      // the pipe open are not waited for beyond a short drain).
      for (int k = 0; k < 20 && Pump(std::chrono::milliseconds(10)); ++k) {
      }
      return exit_code_;
    }
    if (r < 0 && errno != EINTR) {
      exit_code_ = -1;  // not our child any more (reaped elsewhere)
      return exit_code_;
    }
    if (Clock::now() >= deadline) return std::nullopt;
    if (fd_ >= 0) {
      Pump(std::chrono::milliseconds(10));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
}

int Subprocess::WaitToEnd() {
  while (!Wait(std::chrono::hours(1))) {
  }
  return *exit_code_;
}

int Subprocess::Stop(std::chrono::milliseconds grace) {
  if (exit_code_) return *exit_code_;
  Signal(SIGTERM);
  if (const auto code = Wait(grace)) return *code;
  Signal(SIGKILL);
  return WaitToEnd();
}

void Subprocess::Reaped(int wait_status) {
  exit_code_ = ExitCodeOf(wait_status);
  // Whatever is left in the child's process group goes with it.
  if (own_group_) ::kill(-pid_, SIGKILL);
}

std::string Subprocess::TakeOutput() {
  std::string out;
  out.swap(output_);
  return out;
}

void Subprocess::CloseOutput() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void Subprocess::Detach() {
  kill_on_destruction_ = false;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  pid_ = -1;
}

}  // namespace lvt::runtime
