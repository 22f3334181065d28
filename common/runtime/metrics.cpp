#include "runtime/metrics.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <thread>

namespace lvt::runtime {

std::unique_ptr<MetricsServer> MetricsServer::Start(const std::string& address,
                                                    int port,
                                                    std::string* error) {
  std::unique_ptr<MetricsServer> server(new MetricsServer());
  // civetweb wants IPv6 literals in brackets; an IPv4 literal or host name goes as is.
  const bool ipv6 = address.find(':') != std::string::npos && address.front() != '[';
  const std::string host = ipv6 ? "[" + address + "]" : address;
  const std::string bind = host + ":" + std::to_string(port);
  try {
    // One worker thread: a scrape every few seconds needs no more, and threads cost on the
    // shared 2-core machines the lab runs on.
    server->exposer_ = std::make_unique<prometheus::Exposer>(bind, 1);
  } catch (const std::exception& e) {
    if (error != nullptr) *error = "cannot serve metrics on " + bind + ": " + e.what();
    return nullptr;
  }
  const std::vector<int> ports = server->exposer_->GetListeningPorts();
  if (ports.empty()) {
    if (error != nullptr) *error = "cannot serve metrics on " + bind + ": no listening port";
    return nullptr;
  }
  server->registry_ = std::make_shared<prometheus::Registry>();
  server->exposer_->RegisterCollectable(server->registry_);
  server->address_ = address;
  server->port_ = ports.front();
  return server;
}

namespace {
// Opens and closes one TCP connection to the exposer, to wake civetweb's accept loop.
void Poke(const std::string& address, int port) {
  const bool ipv6 = address.find(':') != std::string::npos;
  const int fd = socket(ipv6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  if (ipv6) {
    sockaddr_in6 target{};
    target.sin6_family = AF_INET6;
    target.sin6_port = htons(static_cast<std::uint16_t>(port));
    if (address == "::" || inet_pton(AF_INET6, address.c_str(), &target.sin6_addr) != 1) {
      target.sin6_addr = in6addr_loopback;
    }
    connect(fd, reinterpret_cast<sockaddr*>(&target), sizeof(target));
  } else {
    sockaddr_in target{};
    target.sin_family = AF_INET;
    target.sin_port = htons(static_cast<std::uint16_t>(port));
    if (address == "0.0.0.0" || inet_pton(AF_INET, address.c_str(), &target.sin_addr) != 1) {
      target.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    }
    connect(fd, reinterpret_cast<sockaddr*>(&target), sizeof(target));
  }
  close(fd);
}
}  // namespace

MetricsServer::~MetricsServer() {
  // civetweb's accept loop polls with a 2 s timeout and only then sees the stop flag, which
  // would break the "stopped within a second of SIGTERM" contract. Connecting to our own port
  // wakes the poll at once; we keep poking until the exposer is gone.
  std::atomic<bool> done{false};
  std::thread stopper([this, &done] {
    exposer_.reset();
    done = true;
  });
  while (!done.load()) {
    Poke(address_, port_);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stopper.join();
}

std::string MetricsServer::url() const {
  const bool ipv6 = address_.find(':') != std::string::npos;
  return "http://" + (ipv6 ? "[" + address_ + "]" : address_) + ":" + std::to_string(port_) +
         "/metrics";
}

}  // namespace lvt::runtime
