// Helpers for tests that run real processes: spawn with captured output, wait with a bound,
// scrape HTTP on loopback, receive sd_notify datagrams, make a scratch folder.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "runtime/subprocess.h"

namespace lvt::test {

using Clock = std::chrono::steady_clock;

// The build and source trees, from the environment ctest gives every test. Without it a
// test would guess, and could write into the source tree: it stops instead.
inline std::filesystem::path TreeFromEnvironment(const char* name) {
  const char* dir = std::getenv(name);
  if (dir == nullptr || *dir == '\0') {
    std::fprintf(stderr,
                 "%s is not set: run this test through ctest (ctest --test-dir build -R ...), "
                 "which sets LVT_SOURCE_DIR and LVT_BINARY_DIR\n",
                 name);
    std::exit(2);
  }
  return dir;
}
inline std::filesystem::path BinaryDir() { return TreeFromEnvironment("LVT_BINARY_DIR"); }
inline std::filesystem::path SourceDir() { return TreeFromEnvironment("LVT_SOURCE_DIR"); }

// An emptied folder build/tests/<group>/<name> that is kept after the test, so that its logs
// can be read when a real-process test fails.
inline std::filesystem::path ScratchFolder(const std::string& group, const std::string& name) {
  const std::filesystem::path dir = BinaryDir() / "tests" / group / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// The whole file as text; empty when it cannot be read.
inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Runs argv to its end: the exit code (-1 when it did not end within `timeout`; it is then
// killed) and everything it wrote to stdout and stderr.
inline std::pair<int, std::string> RunToEnd(
    const std::vector<std::string>& argv,
    std::chrono::milliseconds timeout = std::chrono::minutes(2)) {
  runtime::Subprocess child(argv);
  const std::optional<int> code = child.Wait(timeout);
  return {code.value_or(-1), child.output()};
}

// `lvt demo` on `lab_file` for a one-second walk, in domain `domain` with metrics from
// `metrics_base_port`: it calibrates the virtual lab and writes a run config that `lvt up`
// or the services themselves can start, at dir/run/lab.toml (report: dir/demo.json). The
// exit code and output of the demo, as RunToEnd.
// `lvt` is the program to run (default: the build tree's, from LVT_BINARY_DIR as ctest gives
// it; a benchmark started by hand passes the one beside itself).
inline std::pair<int, std::string> CalibrateLab(const std::filesystem::path& dir,
                                                const std::filesystem::path& lab_file,
                                                int domain,
                                                int metrics_base_port,
                                                std::filesystem::path lvt = {}) {
  if (lvt.empty()) lvt = BinaryDir() / "bin" / "lvt";
  return RunToEnd({lvt.string(),
                   "demo",
                   "--lab",
                   lab_file.string(),
                   "--scenario",
                   "walk",
                   "--duration",
                   "1",
                   "--domain",
                   std::to_string(domain),
                   "--metrics-base-port",
                   std::to_string(metrics_base_port),
                   "--workdir",
                   (dir / "run").string(),
                   "--report",
                   (dir / "demo.json").string()},
                  std::chrono::minutes(10));
}

// A new folder <temp>/<prefix>-XXXXXX, made by mkdtemp (the Xs are its template), for a
// benchmark whose folder may outlive it (--keep). Exits naming the reason when it cannot.
inline std::filesystem::path MakeTempFolder(const std::string& prefix) {
  std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
  if (mkdtemp(pattern.data()) == nullptr) {
    std::fprintf(stderr, "cannot make a folder %s: %s\n", pattern.c_str(), std::strerror(errno));
    std::exit(1);
  }
  return pattern;
}

// utime + stime of a process in seconds (fields 14 and 15 of /proc/PID/stat), or nothing when
// it is gone.
inline std::optional<double> ProcessCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  const std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t paren = stat.rfind(')');
  if (paren == std::string::npos || paren + 2 > stat.size()) return std::nullopt;
  std::istringstream fields(stat.substr(paren + 2));
  std::vector<std::string> f((std::istream_iterator<std::string>(fields)),
                             std::istream_iterator<std::string>());
  if (f.size() < 13) return std::nullopt;
  return (std::stod(f[11]) + std::stod(f[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The 1-, 5- and 15-minute load averages, as /proc/loadavg starts.
inline std::string LoadAverages() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

// A fresh folder under the build tree, removed with the object.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) {
    std::filesystem::path base = BinaryDir() / "tests" / "scratch";
    std::filesystem::create_directories(base);
    std::string pattern = (base / (name + "-XXXXXX")).string();
    path_ = mkdtemp(pattern.data());
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path Write(const std::string& file, const std::string& text) const {
    std::ofstream(path_ / file) << text;
    return path_ / file;
  }

 private:
  std::filesystem::path path_;
};

// A child process with its output captured: the project's one subprocess helper
// (runtime/subprocess.h). Wait() returns the exit code (128 + signal when killed).
using Child = runtime::Subprocess;

// Options for a Child whose environment differs from the test's.
inline runtime::SubprocessOptions WithEnvironment(std::map<std::string, std::string> set,
                                                  std::vector<std::string> unset = {}) {
  runtime::SubprocessOptions options;
  options.set_env = std::move(set);
  options.unset_env = std::move(unset);
  return options;
}

// HTTP/1.0 GET over a loopback socket; returns the whole response (headers and body).
inline std::optional<std::string> HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return std::nullopt;
  timeval tv{2, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    close(fd);
    return std::nullopt;
  }
  const std::string request = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  if (send(fd, request.data(), request.size(), MSG_NOSIGNAL) !=
      static_cast<ssize_t>(request.size())) {
    close(fd);
    return std::nullopt;
  }
  std::string response;
  char buffer[4096];
  for (;;) {
    const ssize_t n = recv(fd, buffer, sizeof(buffer), 0);
    if (n <= 0) break;
    response.append(buffer, static_cast<std::size_t>(n));
  }
  close(fd);
  return response;
}

// Value of an unlabelled sample `name` (or `name{labels}` given exactly) in a scrape.
inline std::optional<double> MetricValue(const std::string& scrape, const std::string& series) {
  std::size_t pos = 0;
  while ((pos = scrape.find(series, pos)) != std::string::npos) {
    const bool line_start = pos == 0 || scrape[pos - 1] == '\n';
    const std::size_t after = pos + series.size();
    if (line_start && after < scrape.size() && scrape[after] == ' ') {
      return std::strtod(scrape.c_str() + after + 1, nullptr);
    }
    pos = after;
  }
  return std::nullopt;
}

// A datagram socket standing in for systemd's notify socket. A unix socket path holds at
// most 107 bytes (sockaddr_un::sun_path), and a clone deep in the file system would exceed
// that with any path under its build tree, so the socket lives in a fresh short folder under
// /tmp; a path that still does not fit is refused (bound() false, error() says why), never cut.
class NotifySocket {
 public:
  NotifySocket() {
    char pattern[] = "/tmp/lvt-notify-XXXXXX";
    if (mkdtemp(pattern) == nullptr) {
      error_ = std::string("mkdtemp: ") + std::strerror(errno);
      return;
    }
    dir_ = pattern;
    path_ = dir_ / "notify.sock";
    sockaddr_un address{};
    if (path_.string().size() >= sizeof(address.sun_path)) {
      error_ = "socket path " + path_.string() + " is longer than a unix socket path can be";
      return;
    }
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    address.sun_family = AF_UNIX;
    std::memcpy(address.sun_path, path_.c_str(), path_.string().size() + 1);
    bound_ = bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
    if (!bound_) error_ = "bind " + path_.string() + ": " + std::strerror(errno);
  }
  ~NotifySocket() {
    if (fd_ >= 0) close(fd_);
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;
  bool bound() const { return bound_; }
  const std::string& error() const { return error_; }
  const std::filesystem::path& path() const { return path_; }

  // Collects datagrams until one contains `needle` or `timeout` passes.
  bool WaitFor(const std::string& needle, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      for (const std::string& m : messages_) {
        if (m.find(needle) != std::string::npos) return true;
      }
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buffer[4096];
      const ssize_t n = recv(fd_, buffer, sizeof(buffer), 0);
      if (n > 0) {
        messages_.emplace_back(buffer, static_cast<std::size_t>(n));
        arrivals_.push_back(Clock::now());
      }
    }
  }
  const std::vector<std::string>& messages() const { return messages_; }
  const std::vector<Clock::time_point>& arrivals() const { return arrivals_; }

 private:
  std::vector<Clock::time_point> arrivals_;
  std::filesystem::path dir_;
  std::filesystem::path path_;
  std::string error_;
  int fd_ = -1;
  bool bound_ = false;
  std::vector<std::string> messages_;
};

// True when /proc/<pid> exists and is not a zombie.
inline bool ProcessAlive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  if (!stat) return false;
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const std::size_t close_paren = text.rfind(')');
  return close_paren != std::string::npos && close_paren + 2 < text.size() &&
         text[close_paren + 2] != 'Z' && text[close_paren + 2] != 'X';
}

// Pids of every process whose command line contains `needle` (e.g. a scratch config path).
inline std::vector<pid_t> ProcessesMentioning(const std::string& needle) {
  std::vector<pid_t> pids;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream cmdline(entry.path() / "cmdline");
    std::string text((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>());
    if (text.find(needle) != std::string::npos) {
      const pid_t pid = static_cast<pid_t>(std::stoi(name));
      if (pid != getpid() && ProcessAlive(pid)) pids.push_back(pid);
    }
  }
  return pids;
}

}  // namespace lvt::test
