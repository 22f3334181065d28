#include "runtime/supervisor.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/signalfd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <set>

#include "runtime/subprocess.h"

namespace lvt::runtime {

namespace {

bool IsExecutable(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && access(path.c_str(), X_OK) == 0;
}

std::optional<std::filesystem::path> FindExecutable(const std::string& name,
                                                    const std::filesystem::path& bin_dir) {
  if (!bin_dir.empty() && IsExecutable(bin_dir / name)) return bin_dir / name;
  const char* path_env = std::getenv("PATH");
  std::string_view rest = path_env ? path_env : "";
  while (!rest.empty()) {
    const std::size_t colon = rest.find(':');
    const std::string_view dir = rest.substr(0, colon);
    if (!dir.empty() && IsExecutable(std::filesystem::path(dir) / name)) {
      return std::filesystem::path(dir) / name;
    }
    if (colon == std::string_view::npos) break;
    rest.remove_prefix(colon + 1);
  }
  return std::nullopt;
}

std::string Swap(std::string text, char from, char to) {
  std::replace(text.begin(), text.end(), from, to);
  return text;
}

}  // namespace

LaunchPlan PlanLaunch(const config::LabConfig& lab, const LaunchOverrides& overrides) {
  LaunchPlan plan;
  const std::string file = lab.path.string();
  std::error_code ec;
  const std::filesystem::path config_path = std::filesystem::absolute(lab.path, ec);
  std::set<std::string> wanted(overrides.only.begin(), overrides.only.end());
  for (const std::string& name : overrides.only) {
    if (lab.FindService(name) == nullptr) {
      plan.errors.push_back({file, "services." + name, "no such section, asked for by --only", 0});
    }
  }
  for (const auto& [name, section] : lab.services) {
    if (!section.enabled) continue;
    if (!wanted.empty() && wanted.count(name) == 0) continue;
    std::optional<std::filesystem::path> executable;
    if (!section.command.empty()) {
      if (section.command.find('/') != std::string::npos) {
        const std::filesystem::path path = lab.Resolve(section.command);
        if (IsExecutable(path)) executable = path;
      } else {
        executable = FindExecutable(section.command, overrides.bin_dir);
      }
      if (!executable) {
        plan.errors.push_back({file,
                               "services." + name + ".command",
                               "no executable \"" + section.command + "\" (looked in " +
                                   (section.command.find('/') != std::string::npos
                                        ? lab.folder.string()
                                        : overrides.bin_dir.string() + " and PATH") +
                                   ")",
                               section.line});
        continue;
      }
    } else {
      const std::vector<std::string> candidates = {name,
                                                   "lvt-" + name,
                                                   Swap(name, '-', '_'),
                                                   "lvt_" + Swap(name, '-', '_'),
                                                   Swap(name, '_', '-'),
                                                   "lvt-" + Swap(name, '_', '-')};
      for (const std::string& candidate : candidates) {
        if ((executable = FindExecutable(candidate, overrides.bin_dir))) break;
      }
      if (!executable) {
        plan.errors.push_back({file,
                               "services." + name,
                               "no executable for this service (looked for " + name + ", lvt-" +
                                   name + " in " + overrides.bin_dir.string() +
                                   " and PATH); set command = \"...\"",
                               section.line});
        continue;
      }
    }
    std::vector<int> instances;
    if (section.per_unit) {
      for (const config::UnitConfig& unit : lab.units) instances.push_back(unit.id);
      if (instances.empty()) {
        plan.errors.push_back({file,
                               "services." + name + ".per_unit",
                               "per_unit = true but the lab has no [[unit]]",
                               section.line});
      }
    } else {
      for (int i = 0; i < section.instances; ++i) instances.push_back(i);
    }
    for (const int instance : instances) {
      ProcessSpec spec;
      spec.service = name;
      spec.instance = instance;
      spec.executable = executable->string();
      spec.restart = section.restart;
      spec.args = {
          "--config", config_path.string(), "--name", name, "--instance", std::to_string(instance)};
      if (overrides.dds_domain) {
        spec.args.push_back("--domain");
        spec.args.push_back(std::to_string(*overrides.dds_domain));
      }
      if (!overrides.log_level.empty()) {
        spec.args.push_back("--log-level");
        spec.args.push_back(overrides.log_level);
      }
      spec.args.insert(spec.args.end(), section.args.begin(), section.args.end());
      plan.processes.push_back(std::move(spec));
    }
  }
  if (plan.processes.empty() && plan.errors.empty()) {
    plan.errors.push_back({file, "services", "no enabled [services.<name>] section to start", 0});
  }
  return plan;
}

namespace {

using Clock = std::chrono::steady_clock;

enum class ChildState { kRunning, kWaitingRestart, kExited, kGaveUp };

struct Child {
  const ProcessSpec* spec = nullptr;
  ChildState state = ChildState::kExited;
  Subprocess process;
  std::string partial_line;
  Clock::time_point started;
  Clock::time_point restart_at;
  int consecutive_failures = 0;
  int last_exit_code = 0;
};

class Supervisor {
 public:
  Supervisor(const std::vector<ProcessSpec>& processes, const SupervisorOptions& options)
      : options_(options) {
    children_.resize(processes.size());
    for (std::size_t i = 0; i < processes.size(); ++i) children_[i].spec = &processes[i];
  }

  int Run();

 private:
  void Say(const std::string& text);
  void WriteAll(const std::string& text);
  void Start(Child& child);
  void ReadOutput(Child& child);
  void EmitLine(const Child& child, std::string_view line);
  void Reap();
  void OnExit(Child& child, int wait_status);
  void BeginStop(const char* why);
  void KillAll(int signal_number);
  bool AnyAlive() const;

  SupervisorOptions options_;
  std::vector<Child> children_;
  bool stopping_ = false;
  bool killed_ = false;
  Clock::time_point kill_at_;
  int signal_fd_ = -1;
};

void Supervisor::WriteAll(const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(options_.output_fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // output closed: nothing sensible left to do with the text
    done += static_cast<std::size_t>(n);
  }
}

void Supervisor::Say(const std::string& text) { WriteAll("[lvt-up] " + text + "\n"); }

void Supervisor::EmitLine(const Child& child, std::string_view line) {
  // Keep a child's `<N>` syslog priority first, so journald still parses it when `lvt up`
  // itself runs under systemd.
  std::string out;
  if (line.size() >= 3 && line[0] == '<' && line[2] == '>' && line[1] >= '0' && line[1] <= '7') {
    out.append(line.substr(0, 3));
    line.remove_prefix(3);
  }
  out += "[" + child.spec->tag() + "] ";
  out.append(line);
  out += "\n";
  WriteAll(out);
}

void Supervisor::ReadOutput(Child& child) {
  if (child.process.output_fd() < 0) return;
  const bool open = child.process.Pump(std::chrono::milliseconds(0));
  child.partial_line += child.process.TakeOutput();
  std::size_t start = 0;
  for (std::size_t nl; (nl = child.partial_line.find('\n', start)) != std::string::npos;
       start = nl + 1) {
    EmitLine(child, std::string_view(child.partial_line).substr(start, nl - start));
  }
  child.partial_line.erase(0, start);
  // A child that never ends a line must not grow this buffer without bound; at EOF the
  // last unterminated line is emitted too.
  if (child.partial_line.size() > 64 * 1024 || (!open && !child.partial_line.empty())) {
    EmitLine(child, child.partial_line);
    child.partial_line.clear();
  }
}

void Supervisor::Start(Child& child) {
  const ProcessSpec& spec = *child.spec;
  std::vector<std::string> argv = {spec.executable};
  argv.insert(argv.end(), spec.args.begin(), spec.args.end());
  SubprocessOptions options;
  options.output = SubprocessOptions::Output::kPipe;
  // Own process group, so SIGTERM/SIGKILL to the group reaches anything the service
  // spawns, and a terminal's Ctrl-C reaches only `lvt up`, which then stops the children in
  // order. If `lvt up` dies without stopping them (SIGKILL), the kernel sends SIGTERM.
  options.own_process_group = true;
  options.terminate_with_parent = true;
  child.process = Subprocess(argv, options);
  child.partial_line.clear();
  if (!child.process.started()) {
    Say("cannot start " + spec.tag() + ": " + child.process.error());
    child.state = ChildState::kGaveUp;
    return;
  }
  child.state = ChildState::kRunning;
  child.started = Clock::now();
  Say("started " + spec.tag() + " (pid " + std::to_string(child.process.pid()) +
      "): " + spec.executable);
}

void Supervisor::OnExit(Child& child, int wait_status) {
  ReadOutput(child);
  if (!child.partial_line.empty()) EmitLine(child, child.partial_line);
  child.partial_line.clear();
  // Grandchildren may still hold the pipe; do not wait for them.
  child.process.CloseOutput();
  // Anything the service left behind in its process group goes with it.
  child.process.Reaped(wait_status);
  const std::string tag = child.spec->tag() + " (pid " + std::to_string(child.process.pid()) + ")";
  std::string how;
  bool failed = true;
  int code = -1;
  if (WIFEXITED(wait_status)) {
    code = WEXITSTATUS(wait_status);
    failed = code != 0;
    how = "exited with code " + std::to_string(code);
  } else if (WIFSIGNALED(wait_status)) {
    how = std::string("killed by signal ") + strsignal(WTERMSIG(wait_status));
  }
  child.last_exit_code = code;
  if (stopping_) {
    child.state = ChildState::kExited;
    Say("stopped " + tag + ": " + how);
    return;
  }
  const config::RestartPolicy policy = child.spec->restart;
  // 78 (EX_CONFIG) is a refused configuration: restarting cannot help, as with systemd's
  // RestartPreventExitStatus=78 in our units.
  const bool restart = code != 78 && (policy == config::RestartPolicy::kAlways ||
                                      (policy == config::RestartPolicy::kOnFailure && failed));
  if (!restart) {
    child.state = ChildState::kExited;
    Say(tag + " " + how +
        (code == 78 ? " (configuration refused), not restarted" : ", not restarted"));
    return;
  }
  if (Clock::now() - child.started >= options_.healthy_after) child.consecutive_failures = 0;
  ++child.consecutive_failures;
  if (child.consecutive_failures > options_.max_restarts) {
    child.state = ChildState::kGaveUp;
    Say(tag + " " + how + "; gave up after " + std::to_string(options_.max_restarts) +
        " restarts in a row");
    return;
  }
  auto delay = options_.restart_delay;
  for (int i = 1; i < child.consecutive_failures && delay < options_.max_restart_delay; ++i) {
    delay *= 2;
  }
  delay = std::min(delay, options_.max_restart_delay);
  child.state = ChildState::kWaitingRestart;
  child.restart_at = Clock::now() + delay;
  Say(tag + " " + how + "; restarting in " + std::to_string(delay.count()) + " ms (restart " +
      std::to_string(child.consecutive_failures) + ")");
}

void Supervisor::Reap() {
  for (;;) {
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) return;
    for (Child& child : children_) {
      if (child.process.running() && child.process.pid() == pid) {
        OnExit(child, status);
        break;
      }
    }
    // Other pids are orphaned grandchildren re-parented to us (we are a subreaper): reaped.
  }
}

void Supervisor::KillAll(int signal_number) {
  for (const Child& child : children_) child.process.Signal(signal_number);
}

void Supervisor::BeginStop(const char* why) {
  if (stopping_) {
    // A second Ctrl-C: do not wait out the grace period.
    if (!killed_) {
      Say(std::string(why) + " again: killing every service now");
      KillAll(SIGKILL);
      killed_ = true;
    }
    return;
  }
  stopping_ = true;
  Say(std::string(why) + ": stopping every service (SIGTERM, SIGKILL after " +
      std::to_string(options_.grace.count()) + " ms)");
  for (Child& child : children_) {
    if (child.state == ChildState::kWaitingRestart) child.state = ChildState::kExited;
  }
  KillAll(SIGTERM);
  kill_at_ = Clock::now() + options_.grace;
}

bool Supervisor::AnyAlive() const {
  return std::any_of(children_.begin(), children_.end(), [](const Child& c) {
    return c.state == ChildState::kRunning || c.state == ChildState::kWaitingRestart;
  });
}

int Supervisor::Run() {
  // Orphans of our children become ours and are reaped, instead of escaping to init.
  prctl(PR_SET_CHILD_SUBREAPER, 1);
  sigset_t signals;
  sigemptyset(&signals);
  for (const int s : {SIGCHLD, SIGTERM, SIGINT, SIGHUP}) sigaddset(&signals, s);
  sigset_t previous_mask;
  sigprocmask(SIG_BLOCK, &signals, &previous_mask);
  signal_fd_ = signalfd(-1, &signals, SFD_NONBLOCK | SFD_CLOEXEC);
  if (signal_fd_ < 0) {
    Say(std::string("signalfd: ") + std::strerror(errno));
    sigprocmask(SIG_SETMASK, &previous_mask, nullptr);
    return 1;
  }
  for (Child& child : children_) Start(child);

  while (AnyAlive()) {
    const auto now = Clock::now();
    for (Child& child : children_) {
      if (!stopping_ && child.state == ChildState::kWaitingRestart && now >= child.restart_at) {
        Start(child);
      }
    }
    if (stopping_ && !killed_ && now >= kill_at_) {
      Say("grace period over: SIGKILL to the services still running");
      KillAll(SIGKILL);
      killed_ = true;
    }
    // Sleep until output, a signal, or the next restart / kill deadline.
    auto wake = now + std::chrono::seconds(1);
    for (const Child& child : children_) {
      if (child.state == ChildState::kWaitingRestart) wake = std::min(wake, child.restart_at);
    }
    if (stopping_ && !killed_) wake = std::min(wake, kill_at_);
    const auto timeout_ms = std::chrono::duration_cast<std::chrono::milliseconds>(wake - now);
    std::vector<pollfd> fds;
    std::vector<Child*> owners;
    fds.push_back({signal_fd_, POLLIN, 0});
    owners.push_back(nullptr);
    for (Child& child : children_) {
      if (child.process.output_fd() >= 0) {
        fds.push_back({child.process.output_fd(), POLLIN, 0});
        owners.push_back(&child);
      }
    }
    const int ready = poll(fds.data(),
                           fds.size(),
                           static_cast<int>(std::max<std::int64_t>(0, timeout_ms.count()) + 1));
    if (ready < 0 && errno != EINTR) {
      Say(std::string("poll: ") + std::strerror(errno));
      BeginStop("internal error");
    }
    for (std::size_t i = 1; i < fds.size(); ++i) {
      if (fds[i].revents != 0) ReadOutput(*owners[i]);
    }
    if (fds[0].revents & POLLIN) {
      signalfd_siginfo info{};
      bool child_event = false;
      while (read(signal_fd_, &info, sizeof(info)) == static_cast<ssize_t>(sizeof(info))) {
        if (info.ssi_signo == SIGCHLD) {
          child_event = true;
        } else {
          BeginStop(strsignal(static_cast<int>(info.ssi_signo)));
        }
      }
      if (child_event) Reap();
    }
  }
  // Children that closed their output late, or grandchildren: nothing may outlive us.
  Reap();
  close(signal_fd_);
  sigprocmask(SIG_SETMASK, &previous_mask, nullptr);
  if (stopping_) {
    Say("all services stopped");
    return 0;
  }
  const bool all_ok = std::all_of(children_.begin(), children_.end(), [](const Child& c) {
    return c.state == ChildState::kExited && c.last_exit_code == 0;
  });
  Say(all_ok ? "every service exited cleanly" : "every service has stopped, some failed");
  return all_ok ? 0 : 1;
}

}  // namespace

int Supervise(const std::vector<ProcessSpec>& processes, const SupervisorOptions& options) {
  Supervisor supervisor(processes, options);
  return supervisor.Run();
}

}  // namespace lvt::runtime
