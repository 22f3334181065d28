#include "runtime/shutdown.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cassert>
#include <cerrno>
#include <csignal>
#include <cstring>

namespace lvt::runtime {

void ShutdownToken::RequestStop(const std::string& reason) {
  std::vector<std::function<void()>> callbacks;
  {
    std::unique_lock lock(mutex_);
    if (stopped_.load(std::memory_order_relaxed)) {
      // A second caller returns only once the first one's callbacks are done, so whoever
      // requests a stop may then destroy what those callbacks touch.
      if (callback_thread_ != std::this_thread::get_id()) {
        wake_.wait(lock, [this] { return !callbacks_running_; });
      }
      return;
    }
    reason_ = reason;
    stopped_.store(true, std::memory_order_release);
    callbacks.swap(callbacks_);
    callbacks_running_ = true;
    callback_thread_ = std::this_thread::get_id();
  }
  wake_.notify_all();
  for (auto& callback : callbacks) callback();
  {
    std::lock_guard lock(mutex_);
    callbacks_running_ = false;
    callback_thread_ = std::thread::id();
  }
  wake_.notify_all();
}

std::string ShutdownToken::reason() const {
  std::lock_guard lock(mutex_);
  return reason_;
}

bool ShutdownToken::WaitFor(std::chrono::nanoseconds timeout) const {
  // A service loop asks with a zero timeout once per step (1 kHz in the mirror controller):
  // answer from the flag, without the lock and the futex call a zero-time wait still makes.
  if (timeout <= std::chrono::nanoseconds::zero() || stopped_.load(std::memory_order_acquire))
    return stopped_.load(std::memory_order_acquire);
  std::unique_lock lock(mutex_);
  return wake_.wait_for(lock, timeout, [this] { return stopped_.load(std::memory_order_acquire); });
}

void ShutdownToken::Wait() const {
  std::unique_lock lock(mutex_);
  wake_.wait(lock, [this] { return stopped_.load(std::memory_order_acquire); });
}

void ShutdownToken::OnStop(std::function<void()> callback) {
  {
    std::lock_guard lock(mutex_);
    if (!stopped_.load(std::memory_order_relaxed)) {
      callbacks_.push_back(std::move(callback));
      return;
    }
  }
  callback();
}

namespace {

// Self-pipe: [0] read by the watcher thread, [1] written by the handler.
int g_signal_pipe[2] = {-1, -1};
volatile sig_atomic_t g_signals_seen = 0;
constexpr int kHandledSignals[] = {SIGTERM, SIGINT, SIGHUP};
struct sigaction g_previous[3];

// Byte value 0 means "watcher, exit" (written by the destructor).
void OnSignal(int signal_number) {
  const int saved_errno = errno;
  g_signals_seen = g_signals_seen + 1;
  if (g_signals_seen > 1) _exit(128 + signal_number);
  const unsigned char byte = static_cast<unsigned char>(signal_number);
  [[maybe_unused]] const ssize_t n = write(g_signal_pipe[1], &byte, 1);
  errno = saved_errno;
}

}  // namespace

SignalShutdown::SignalShutdown(ShutdownToken& token) : token_(token) {
  assert(g_signal_pipe[0] < 0 && "one SignalShutdown per process");
  if (pipe2(g_signal_pipe, O_CLOEXEC) != 0) {
    // Without the pipe no signal can be forwarded; fail loudly rather than ignore SIGTERM.
    std::perror("lvt runtime: pipe2");
    std::abort();
  }
  g_signals_seen = 0;
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  for (std::size_t i = 0; i < std::size(kHandledSignals); ++i) {
    sigaction(kHandledSignals[i], &action, &g_previous[i]);
  }
  watcher_ = std::thread([this] {
    for (;;) {
      unsigned char byte = 0;
      const ssize_t n = read(g_signal_pipe[0], &byte, 1);
      if (n < 0 && errno == EINTR) continue;
      if (n != 1 || byte == 0) return;
      token_.RequestStop(std::string("signal ") + strsignal(byte));
    }
  });
}

SignalShutdown::~SignalShutdown() {
  for (std::size_t i = 0; i < std::size(kHandledSignals); ++i) {
    sigaction(kHandledSignals[i], &g_previous[i], nullptr);
  }
  const unsigned char stop = 0;
  [[maybe_unused]] const ssize_t n = write(g_signal_pipe[1], &stop, 1);
  watcher_.join();
  close(g_signal_pipe[0]);
  close(g_signal_pipe[1]);
  g_signal_pipe[0] = g_signal_pipe[1] = -1;
}

}  // namespace lvt::runtime
