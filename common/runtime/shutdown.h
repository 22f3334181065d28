// Cooperative shutdown. A service loop waits on the token instead of sleeping, so a stop
// request (SIGTERM from systemd or `lvt up`, Ctrl-C) wakes it at once and the process exits
// well within the one second the operations contract allows (docs/operations.md).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace lvt::runtime {

class ShutdownToken {
 public:
  ShutdownToken() = default;
  ShutdownToken(const ShutdownToken&) = delete;
  ShutdownToken& operator=(const ShutdownToken&) = delete;

  // Idempotent; the first reason is kept. Runs the OnStop callbacks once, on the first
  // caller's thread, outside the token's lock; later callers wait until they have run.
  void RequestStop(const std::string& reason);
  bool stop_requested() const { return stopped_.load(std::memory_order_acquire); }
  std::string reason() const;

  // Returns true when a stop was requested (at once or during the wait), false on timeout.
  bool WaitFor(std::chrono::nanoseconds timeout) const;
  void Wait() const;

  // Called once when the stop is requested (immediately if it already was). Use it to wake
  // waits the token does not own, e.g. trigger a DDS guard condition.
  void OnStop(std::function<void()> callback);

 private:
  std::atomic<bool> stopped_{false};
  mutable std::mutex mutex_;
  mutable std::condition_variable wake_;
  std::string reason_;
  std::vector<std::function<void()>> callbacks_;
  bool callbacks_running_ = false;
  std::thread::id callback_thread_;
};

// Turns SIGTERM, SIGINT and SIGHUP into token.RequestStop(). The handler only writes to a
// pipe (async-signal-safe); a watcher thread reads it and stops the token, so callbacks run in
// normal thread context. A second signal while stopping ends the process at once
// (_exit(128 + signal)), the usual "press Ctrl-C twice" escape from a stuck shutdown.
// One instance per process; destroying it restores the previous handlers.
class SignalShutdown {
 public:
  explicit SignalShutdown(ShutdownToken& token);
  ~SignalShutdown();
  SignalShutdown(const SignalShutdown&) = delete;
  SignalShutdown& operator=(const SignalShutdown&) = delete;

 private:
  ShutdownToken& token_;
  std::thread watcher_;
};

}  // namespace lvt::runtime
