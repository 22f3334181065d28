// systemd service notifications (sd_notify(3)): READY=1 once the service is set up,
// WATCHDOG=1 while it is healthy, STOPPING=1 when it begins to shut down, STATUS= text for
// `systemctl status`. All calls are no-ops when NOTIFY_SOCKET is not set (not under systemd
// with Type=notify), so services call them unconditionally.
#pragma once

#include <chrono>
#include <optional>
#include <string>

namespace lvt::runtime {

class SystemdNotifier {
 public:
  SystemdNotifier();

  bool enabled() const { return enabled_; }
  // The WatchdogSec= interval when systemd (WATCHDOG_USEC, WATCHDOG_PID) asks for pings.
  std::optional<std::chrono::microseconds> watchdog_interval() const { return watchdog_; }

  void Ready(const std::string& status);
  void Status(const std::string& status);
  void Watchdog();
  void Stopping(const std::string& status);

 private:
  void Send(const std::string& message);

  bool enabled_ = false;
  std::optional<std::chrono::microseconds> watchdog_;
};

}  // namespace lvt::runtime
