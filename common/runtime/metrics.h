// One Prometheus exposer per service instance (docs/operations.md, "Metrics"). It binds the
// configured address (127.0.0.1 unless the lab config says otherwise); port 0 lets the kernel
// pick a free port, which the service then logs and which tests read back.
#pragma once

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>

#include <memory>
#include <string>

namespace lvt::runtime {

class MetricsServer {
 public:
  // Starts serving /metrics on address:port. On failure (address in use, bad address) returns
  // nullptr and sets *error to a message with the address.
  static std::unique_ptr<MetricsServer> Start(const std::string& address,
                                              int port,
                                              std::string* error);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  prometheus::Registry& registry() { return *registry_; }
  const std::shared_ptr<prometheus::Registry>& shared_registry() const { return registry_; }
  int port() const { return port_; }
  const std::string& address() const { return address_; }
  std::string url() const;  // http://address:port/metrics

 private:
  MetricsServer() = default;
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  std::string address_;
  int port_ = 0;
};

}  // namespace lvt::runtime
