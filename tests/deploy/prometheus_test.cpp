// The real Prometheus (Debian's `prometheus`) scraping a running walk demo with the
// configuration `lvt prometheus-config` makes of the demo's lab file (issue 16): every
// service's target is up, and every query of the shipped dashboard (deploy/grafana) returns
// data through Prometheus' HTTP API. DDS domain 130, ports 19600-19699 (docs/architecture.md).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "process_util.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using lvt::test::Child;
using nlohmann::json;

constexpr int kDomain = 130;
constexpr int kMetricsBase = 19600;
constexpr int kPrometheusPort = 19690;

std::string UrlEncoded(const std::string& text) {
  std::string out;
  for (const unsigned char c : text) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof(hex), "%%%02X", c);
      out += hex;
    }
  }
  return out;
}

// The JSON body of a Prometheus API answer, or null.
json Api(const std::string& path) {
  const std::optional<std::string> response = lvt::test::HttpGet(kPrometheusPort, path);
  if (!response) return nullptr;
  const std::size_t body = response->find("\r\n\r\n");
  if (body == std::string::npos) return nullptr;
  return json::parse(response->substr(body + 4), nullptr, false);
}

json Query(const std::string& expr) { return Api("/api/v1/query?query=" + UrlEncoded(expr)); }

// Polls until `done` or `timeout`; false on timeout.
template <typename F>
bool WaitUntil(F done, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(250ms);
  }
  return false;
}

TEST(Prometheus, ScrapesEveryServiceAndAnswersEveryDashboardQuery) {
  const fs::path prometheus_bin = "/usr/bin/prometheus";
  ASSERT_TRUE(fs::exists(prometheus_bin))
      << "Debian's prometheus package is a test dependency (deploy/debian-packages-test.txt)";
  const fs::path dir = lvt::test::ScratchFolder("deploy", "prometheus");
  const fs::path lvt = lvt::test::BinaryDir() / "bin" / "lvt";
  const fs::path source = lvt::test::SourceDir();
  lvt::runtime::SubprocessOptions to_file;
  to_file.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  to_file.output_file = dir / "demo.log";
  Child demo({lvt.string(),
              "demo",
              "--scenario",
              "walk",
              "--duration",
              "40",
              "--domain",
              std::to_string(kDomain),
              "--metrics-base-port",
              std::to_string(kMetricsBase),
              "--workdir",
              (dir / "run").string(),
              "--lab",
              (source / "deploy/labs/virtual-lab-2.toml").string()},
             to_file);
  // The run's lab file is written before the services start; its ports are the scrape targets.
  const fs::path run_lab = dir / "run" / "lab.toml";
  ASSERT_TRUE(WaitUntil([&] { return fs::exists(run_lab); }, 120s)) << demo.output();
  Child config({lvt.string(),
                "prometheus-config",
                run_lab.string(),
                "--scrape-interval-s",
                "1",
                "--output",
                (dir / "prometheus.yml").string()});
  ASSERT_EQ(config.Wait(30s).value_or(-1), 0) << config.output();

  lvt::runtime::SubprocessOptions prom_log;
  prom_log.output = lvt::runtime::SubprocessOptions::Output::kAppendToFile;
  prom_log.output_file = dir / "prometheus.log";
  Child prometheus({prometheus_bin.string(),
                    "--config.file=" + (dir / "prometheus.yml").string(),
                    "--storage.tsdb.path=" + (dir / "tsdb").string(),
                    "--web.listen-address=127.0.0.1:" + std::to_string(kPrometheusPort)},
                   prom_log);

  // Every target up: every service of the demo serves its metrics where the config says.
  int targets = 0;
  const bool all_up = WaitUntil(
      [&] {
        const json t = Api("/api/v1/targets");
        if (!t.is_object() || !t.contains("data")) return false;
        const json& active = t["data"]["activeTargets"];
        targets = static_cast<int>(active.size());
        for (const json& a : active)
          if (a.value("health", "") != "up") return false;
        return targets >= 7;
      },
      120s);
  ASSERT_TRUE(all_up) << targets << " targets; " << prometheus.output();
  // Tracking has begun (calibration done, frames flowing), then a few scrapes for the rates.
  ASSERT_TRUE(WaitUntil(
      [&] {
        const json r = Query("sum(lvt_tracker_instants_solved_total)");
        if (!r.is_object() || r["data"]["result"].empty()) return false;
        return std::stod(r["data"]["result"][0]["value"][1].get<std::string>()) > 0.0;
      },
      120s))
      << demo.output();
  std::this_thread::sleep_for(5s);

  std::ifstream dashboard_in(source / "deploy/grafana/lvt-dashboard.json");
  const json dashboard = json::parse(dashboard_in, nullptr, false);
  ASSERT_TRUE(dashboard.is_object());
  int queries = 0, with_data = 0;
  for (const json& panel : dashboard["panels"]) {
    for (const json& target : panel["targets"]) {
      const std::string expr = target["expr"].get<std::string>();
      const json r = Query(expr);
      ++queries;
      ASSERT_TRUE(r.is_object()) << expr;
      EXPECT_EQ(r.value("status", ""), "success") << expr << ": " << r.dump();
      const bool data = r["data"]["result"].is_array() && !r["data"]["result"].empty();
      EXPECT_TRUE(data) << panel["title"] << ": " << expr << " returned no series";
      with_data += data ? 1 : 0;
    }
  }
  std::printf("[measured] %d targets up; %d of %d dashboard queries returned data\n",
              targets,
              with_data,
              queries);
  // docs/metrics.md names every lvt_ metric the running services export.
  std::ifstream doc_in(source / "docs/metrics.md");
  const std::string doc((std::istreambuf_iterator<char>(doc_in)), std::istreambuf_iterator<char>());
  const json names = Api("/api/v1/label/__name__/values");
  ASSERT_TRUE(names.is_object() && names["data"].is_array());
  int documented = 0;
  for (const json& n : names["data"]) {
    std::string name = n.get<std::string>();
    if (name.rfind("lvt_", 0) != 0) continue;
    for (const std::string suffix : {"_bucket", "_sum", "_count"}) {
      if (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0 &&
          doc.find("`" + name + "`") == std::string::npos)
        name.resize(name.size() - suffix.size());  // a histogram's series
    }
    EXPECT_NE(doc.find("`" + name + "`"), std::string::npos)
        << name << " is exported but not in docs/metrics.md";
    ++documented;
  }
  EXPECT_GT(documented, 40);
  // The alarms (deploy/prometheus/lvt-alerts.yml, written beside the configuration): every
  // rule loaded and evaluated without error against the lab's real series.
  int rules = 0, healthy = 0;
  const bool evaluated = WaitUntil(
      [&] {
        const json r = Api("/api/v1/rules");
        if (!r.is_object() || !r.contains("data")) return false;
        rules = healthy = 0;
        for (const json& group : r["data"]["groups"]) {
          for (const json& rule : group["rules"]) {
            ++rules;
            healthy += rule.value("health", "") == "ok" ? 1 : 0;
          }
        }
        return rules > 0 && healthy == rules;
      },
      60s);
  std::printf("[measured] %d of %d alert rules evaluated healthy\n", healthy, rules);
  EXPECT_TRUE(evaluated) << healthy << " of " << rules << " rules healthy";
  EXPECT_EQ(rules, 10);
  prometheus.Signal(SIGTERM);
  EXPECT_TRUE(prometheus.Wait(30s).has_value());
  // The demo ends by itself after its 40 s and stops its services.
  EXPECT_TRUE(demo.Wait(180s).has_value()) << demo.output();
}

}  // namespace
