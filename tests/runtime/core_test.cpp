// In-process parts of the runtime: log formats, log level choice, shutdown token and signals,
// the metrics exposer, sd_notify datagrams.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <random>
#include <thread>

#include "process_util.h"
#include "runtime/logging.h"
#include "runtime/metrics.h"
#include "runtime/shutdown.h"
#include "runtime/systemd_notify.h"

namespace lvt::runtime {
namespace {

std::string Captured(std::FILE* file) {
  std::fflush(file);
  std::rewind(file);
  std::string text;
  char buffer[1024];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), file)) > 0) text.append(buffer, n);
  return text;
}

TEST(Logging, JournalStyleHasPriorityPrefixPerLineAndNoTimestamp) {
  std::FILE* file = std::tmpfile();
  ASSERT_NE(file, nullptr);
  auto logger = MakeLogger("t", file, LogStyle::kJournal, spdlog::level::debug);
  logger->info("hello");
  logger->warn("two\nlines");
  logger->error("bad");
  logger->critical("worse");
  logger->debug("detail");
  logger->trace("hidden below the level");
  EXPECT_EQ(Captured(file), "<6>hello\n<4>two\n<4>lines\n<3>bad\n<2>worse\n<7>detail\n");
  std::fclose(file);
}

TEST(Logging, PlainStyleHasTimestampLevelAndNoColour) {
  std::FILE* file = std::tmpfile();
  auto logger = MakeLogger("t", file, LogStyle::kPlain, spdlog::level::info);
  logger->warn("watch out {}", 3);
  const std::string text = Captured(file);
  // 2026-12-13T03:25:08.123 warning watch out 3
  EXPECT_TRUE(std::regex_match(
      text, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3} warning watch out 3\n)")))
      << text;
  EXPECT_EQ(text.find('\033'), std::string::npos);
  std::fclose(file);
}

TEST(Logging, TerminalStyleColoursTheLevel) {
  std::FILE* file = std::tmpfile();
  auto logger = MakeLogger("t", file, LogStyle::kTerminal, spdlog::level::info);
  logger->error("red");
  const std::string text = Captured(file);
  EXPECT_NE(text.find("\033[1;31merror\033[0m"), std::string::npos) << text;
  std::fclose(file);
}

TEST(Logging, ObserverCountsMessagesAtOrAboveTheLevel) {
  std::FILE* file = std::tmpfile();
  int counts[spdlog::level::n_levels] = {};
  auto logger = MakeLogger(
      "t", file, LogStyle::kPlain, spdlog::level::warn, [&](spdlog::level::level_enum l) {
        ++counts[l];
      });
  std::mt19937 rng(3);
  int expected[spdlog::level::n_levels] = {};
  for (int i = 0; i < 300; ++i) {
    const auto level = static_cast<spdlog::level::level_enum>(rng() % 6);
    logger->log(level, "m{}", i);
    if (level >= spdlog::level::warn) ++expected[level];
  }
  for (int l = 0; l < spdlog::level::n_levels; ++l) EXPECT_EQ(counts[l], expected[l]) << l;
  std::fclose(file);
}

TEST(Logging, JournalDetectedOnlyWhenStreamMatches) {
  std::FILE* file = std::tmpfile();
  struct stat info {};
  ASSERT_EQ(fstat(fileno(file), &info), 0);
  const std::string matching = std::to_string(info.st_dev) + ":" + std::to_string(info.st_ino);
  setenv("JOURNAL_STREAM", matching.c_str(), 1);
  EXPECT_EQ(DetectLogStyle(fileno(file)), LogStyle::kJournal);
  // Inherited by a child whose stderr went elsewhere: not the journal any more.
  const std::string other = std::to_string(info.st_dev) + ":" + std::to_string(info.st_ino + 1);
  setenv("JOURNAL_STREAM", other.c_str(), 1);
  EXPECT_EQ(DetectLogStyle(fileno(file)), LogStyle::kPlain);
  unsetenv("JOURNAL_STREAM");
  EXPECT_EQ(DetectLogStyle(fileno(file)), LogStyle::kPlain);
  std::fclose(file);
}

TEST(Logging, LevelPrecedenceCommandLineEnvironmentConfig) {
  unsetenv("LVT_LOG_LEVEL");
  std::string bad;
  EXPECT_EQ(ChooseLogLevel("", std::nullopt, &bad), spdlog::level::info);
  EXPECT_EQ(ChooseLogLevel("", std::string("debug"), &bad), spdlog::level::debug);
  setenv("LVT_LOG_LEVEL", "warn", 1);
  EXPECT_EQ(ChooseLogLevel("", std::string("debug"), &bad), spdlog::level::warn);
  EXPECT_EQ(ChooseLogLevel("trace", std::string("debug"), &bad), spdlog::level::trace);
  setenv("LVT_LOG_LEVEL", "shouty", 1);
  EXPECT_FALSE(ChooseLogLevel("", std::nullopt, &bad).has_value());
  EXPECT_EQ(bad, "LVT_LOG_LEVEL = shouty");
  unsetenv("LVT_LOG_LEVEL");
  EXPECT_FALSE(ChooseLogLevel("noisy", std::nullopt, &bad).has_value());
  EXPECT_EQ(bad, "--log-level = noisy");
}

TEST(Shutdown, WaitReturnsOnTimeoutAndOnStop) {
  ShutdownToken token;
  EXPECT_FALSE(token.WaitFor(std::chrono::milliseconds(5)));
  int callbacks = 0;
  token.OnStop([&] { ++callbacks; });
  std::thread stopper([&] { token.RequestStop("test"); });
  // Bounded by the test TIMEOUT, not by a wall-clock assertion.
  token.Wait();
  stopper.join();
  EXPECT_TRUE(token.stop_requested());
  EXPECT_TRUE(token.WaitFor(std::chrono::hours(1)));  // returns at once once stopped
  token.RequestStop("second");
  EXPECT_EQ(token.reason(), "test");
  EXPECT_EQ(callbacks, 1);
  token.OnStop([&] { ++callbacks; });  // registered late: runs at once
  EXPECT_EQ(callbacks, 2);
}

TEST(Shutdown, ManyWaitersAllWake) {
  for (int trial = 0; trial < 20; ++trial) {
    ShutdownToken token;
    std::atomic<int> woken{0};
    std::vector<std::thread> waiters;
    for (int i = 0; i < 8; ++i) {
      waiters.emplace_back([&] {
        while (!token.WaitFor(std::chrono::milliseconds(50))) {
        }
        ++woken;
      });
    }
    token.RequestStop("trial");
    for (auto& t : waiters) t.join();
    EXPECT_EQ(woken.load(), 8);
  }
}

TEST(Shutdown, SecondCallerWaitsForTheCallbacks) {
  for (int trial = 0; trial < 20; ++trial) {
    ShutdownToken token;
    std::atomic<bool> callback_done{false};
    token.OnStop([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      callback_done = true;
    });
    std::thread first([&] { token.RequestStop("first"); });
    while (!token.stop_requested()) std::this_thread::yield();
    token.RequestStop("second");
    EXPECT_TRUE(callback_done.load());
    first.join();
  }
}

TEST(Shutdown, SigtermAndSigintStopTheToken) {
  for (const int signal_number : {SIGTERM, SIGINT, SIGHUP}) {
    ShutdownToken token;
    {
      SignalShutdown signals(token);
      kill(getpid(), signal_number);
      token.Wait();
    }
    EXPECT_NE(token.reason().find(strsignal(signal_number)), std::string::npos) << token.reason();
  }
}

TEST(Metrics, ExposerPicksAPortAndServesTheRegistry) {
  std::string error;
  auto server = MetricsServer::Start("127.0.0.1", 0, &error);
  ASSERT_NE(server, nullptr) << error;
  EXPECT_GT(server->port(), 0);
  EXPECT_EQ(server->url(), "http://127.0.0.1:" + std::to_string(server->port()) + "/metrics");
  auto& counter = prometheus::BuildCounter()
                      .Name("lvt_test_total")
                      .Help("t")
                      .Register(server->registry())
                      .Add({});
  counter.Increment(41);
  counter.Increment();
  const auto scrape = test::HttpGet(server->port(), "/metrics");
  ASSERT_TRUE(scrape.has_value());
  EXPECT_NE(scrape->find("200 OK"), std::string::npos);
  EXPECT_EQ(test::MetricValue(*scrape, "lvt_test_total"), 42.0);
  // The same port cannot be bound twice: the error names the address.
  auto second = MetricsServer::Start("127.0.0.1", server->port(), &error);
  EXPECT_EQ(second, nullptr);
  EXPECT_NE(error.find("127.0.0.1:" + std::to_string(server->port())), std::string::npos) << error;
}

TEST(SystemdNotify, DatagramsReachTheNotifySocket) {
  test::NotifySocket socket;
  ASSERT_TRUE(socket.bound()) << socket.error();
  setenv("NOTIFY_SOCKET", socket.path().c_str(), 1);
  setenv("WATCHDOG_USEC", "300000", 1);
  unsetenv("WATCHDOG_PID");
  SystemdNotifier notifier;
  EXPECT_TRUE(notifier.enabled());
  ASSERT_TRUE(notifier.watchdog_interval().has_value());
  EXPECT_EQ(notifier.watchdog_interval()->count(), 300000);
  notifier.Ready("up\nand running");
  notifier.Watchdog();
  notifier.Stopping("bye");
  EXPECT_TRUE(socket.WaitFor("STOPPING=1", std::chrono::seconds(5)));
  ASSERT_EQ(socket.messages().size(), 3u);
  EXPECT_EQ(socket.messages()[0], "READY=1\nSTATUS=up and running");
  EXPECT_EQ(socket.messages()[1], "WATCHDOG=1");
  EXPECT_EQ(socket.messages()[2], "STOPPING=1\nSTATUS=bye");
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  SystemdNotifier off;
  EXPECT_FALSE(off.enabled());
  EXPECT_FALSE(off.watchdog_interval().has_value());
  off.Ready("nobody listens");  // a no-op, not an error
}

}  // namespace
}  // namespace lvt::runtime
