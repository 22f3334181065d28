// `lvt up` on fixture labs, as real processes: it starts every service the config names,
// tags their output, restarts one killed with SIGKILL, stops all on SIGTERM and leaves no
// process behind (checked in /proc), even when `lvt up` itself is killed.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/service_status.h"
#include "process_util.h"

namespace lvt::test {
namespace {

using std::chrono::milliseconds;

std::string Lvt() { return (BinaryDir() / "bin" / "lvt").string(); }

std::string Unit(int id) {
  return "[[unit]]\nid = " + std::to_string(id) + "\ncamera = \"selspot-" + std::to_string(id) +
         "\"\nframe_rate_hz = 200.0\nencoder_rate_hz = 1000.0\n[unit.mirror_drive]\n"
         "max_speed_rad_s = 12.566\nmax_accel_rad_s2 = 25.0\nsoft_limit_min_rad = -3.1\n"
         "soft_limit_max_rad = 3.1\nencoder_counts_per_rev = 655360\n";
}

// Two services: alpha once per unit (units 1 and 2), beta once.
std::string TwoServiceLab(const std::string& extra_beta = "") {
  return "[lab]\nname = \"launcher-lab\"\ndds_domain = 36\n" + Unit(1) + Unit(2) +
         "[services.alpha]\ncommand = \"lvt-fixture-unit\"\nper_unit = true\ntick_ms = 20\n"
         "[services.beta]\ncommand = \"lvt-fixture-service\"\ntick_ms = 20\n" +
         extra_beta;
}

pid_t ParentOf(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const std::size_t close_paren = text.rfind(')');
  if (close_paren == std::string::npos) return -1;
  std::istringstream rest(text.substr(close_paren + 2));
  char state = 0;
  pid_t parent = -1;
  rest >> state >> parent;
  return parent;
}

// Waits for "[lvt-up] started TAG (pid N)" after `from`; returns N.
pid_t WaitStarted(Child& up, const std::string& tag, std::size_t from = 0) {
  const auto match = up.WaitForOutput(
      std::regex("\\[lvt-up\\] started " + tag + " \\(pid (\\d+)\\)"), milliseconds(20000), from);
  return match ? static_cast<pid_t>(std::stoi((*match)[1].str())) : -1;
}

bool AllGone(const std::vector<pid_t>& pids, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    bool any = false;
    for (const pid_t pid : pids) any = any || ProcessAlive(pid);
    if (!any) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(milliseconds(20));
  }
}

TEST(Launcher, StartsRestartsAndStopsEveryService) {
  ScratchDir dir("up");
  const auto config = dir.Write("lab.toml", TwoServiceLab());
  Child up({Lvt(), "up", config.string(), "--domain", "36", "--grace-ms", "3000"});
  const pid_t alpha1 = WaitStarted(up, "alpha@1");
  const pid_t alpha2 = WaitStarted(up, "alpha@2");
  const pid_t beta = WaitStarted(up, "beta@0");
  ASSERT_GT(alpha1, 0) << up.output();
  ASSERT_GT(alpha2, 0) << up.output();
  ASSERT_GT(beta, 0) << up.output();
  // Each one runs, says so in its own tagged lines, and is a child of `lvt up`.
  for (const std::string tag : {"alpha@1", "alpha@2", "beta@0"}) {
    ASSERT_TRUE(
        up.WaitForOutput(std::regex("\\[" + tag + "\\] .*state RUNNING"), milliseconds(20000)))
        << tag << "\n"
        << up.output();
  }
  EXPECT_TRUE(up.WaitForOutput(std::regex(R"(\[alpha@2\] .*for unit 2 \(camera selspot-2\))"),
                               milliseconds(1000)))
      << up.output();
  for (const pid_t pid : {alpha1, alpha2, beta}) EXPECT_EQ(ParentOf(pid), up.pid());
  // The --domain override reaches the children.
  EXPECT_TRUE(up.WaitForOutput(std::regex(R"(\[beta@0\] .*DDS domain 36)"), milliseconds(1000)));

  // SIGKILL one: it is restarted (new pid), the others keep running.
  const std::size_t mark = up.output().size();
  ASSERT_EQ(kill(beta, SIGKILL), 0);
  ASSERT_TRUE(up.WaitForOutput(std::regex("beta@0 \\(pid " + std::to_string(beta) +
                                          "\\) killed by signal Killed; restarting in 100 ms"),
                               milliseconds(20000),
                               mark))
      << up.output();
  const pid_t beta2 = WaitStarted(up, "beta@0", mark);
  ASSERT_GT(beta2, 0) << up.output();
  EXPECT_NE(beta2, beta);
  const std::size_t restarted_at = up.output().find("started beta@0 (pid " + std::to_string(beta2));
  ASSERT_TRUE(up.WaitForOutput(
      std::regex(R"(\[beta@0\] .*state RUNNING)"), milliseconds(20000), restarted_at))
      << up.output();
  EXPECT_TRUE(ProcessAlive(alpha1));
  EXPECT_TRUE(ProcessAlive(alpha2));
  EXPECT_FALSE(ProcessAlive(beta));

  // SIGTERM to `lvt up`: every service stops cleanly, then `lvt up` exits 0.
  up.Signal(SIGTERM);
  const auto status = up.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value()) << up.output();
  EXPECT_EQ(*status, 0) << up.output();
  EXPECT_NE(up.output().find("[lvt-up] all services stopped"), std::string::npos) << up.output();
  for (const std::string tag : {"alpha@1", "alpha@2", "beta@0"}) {
    EXPECT_TRUE(std::regex_search(
        up.output(), std::regex("stopped " + tag + " \\(pid \\d+\\): exited with code 0")))
        << tag << "\n"
        << up.output();
  }
  // No orphans: none of the pids lives, and no process mentions this lab's config any more.
  EXPECT_TRUE(AllGone({alpha1, alpha2, beta, beta2}, milliseconds(2000)));
  EXPECT_TRUE(ProcessesMentioning(config.string()).empty());
}

const dds::ServiceStatusEntry* Find(const std::vector<dds::ServiceStatusEntry>& entries,
                                    const std::string& service,
                                    int instance) {
  for (const auto& e : entries) {
    if (e.service == service && e.instance_id == instance) return &e;
  }
  return nullptr;
}

TEST(Launcher, ServiceStatusShowsTheServicesAndAKilledOneGoneWithinItsLease) {
  ScratchDir dir("up-status");
  // beta is not restarted, so its ServiceStatus instance must turn not-alive and stay so.
  const auto config = dir.Write("lab.toml", TwoServiceLab("restart = \"no\"\n"));
  dds::Participant participant(38, dds::ChooseProfile());
  dds::ServiceStatusMonitor monitor(participant);
  Child up({Lvt(), "up", config.string(), "--domain", "38"});
  const pid_t beta = WaitStarted(up, "beta@0");
  ASSERT_GT(beta, 0) << up.output();
  const bool all_running = monitor.WaitUntil(
      [](const std::vector<dds::ServiceStatusEntry>& entries) {
        int running = 0;
        for (const auto& [service, instance] :
             std::vector<std::pair<std::string, int>>{{"alpha", 1}, {"alpha", 2}, {"beta", 0}}) {
          const auto* e = Find(entries, service, instance);
          running += e != nullptr && e->alive && e->state == lvt_SERVICE_RUNNING;
        }
        return running == 3;
      },
      std::chrono::seconds(20));
  ASSERT_TRUE(all_running) << up.output();
  const auto entries = monitor.Entries();
  EXPECT_EQ(Find(entries, "beta", 0)->pid, beta);
  EXPECT_EQ(Find(entries, "alpha", 1)->config_hash.size(), 16u);

  // `lvt status` (services/lvt/cmd_status.cpp) lists the three as RUNNING ...
  Child status_before(
      {Lvt(), "status", "--config", config.string(), "--domain", "38", "--wait", "1"});
  ASSERT_TRUE(status_before.Wait(milliseconds(20000)).has_value());
  for (const std::string row :
       {R"(alpha\s+1\s+RUNNING)", R"(alpha\s+2\s+RUNNING)", R"(beta\s+0\s+RUNNING)"}) {
    EXPECT_TRUE(std::regex_search(status_before.output(), std::regex(row)))
        << row << "\n"
        << status_before.output();
  }
  // ... and one listening while beta is killed shows it GONE once its lease has run out.
  Child status_during(
      {Lvt(), "status", "--config", config.string(), "--domain", "38", "--wait", "4"});
  std::this_thread::sleep_for(milliseconds(500));

  ASSERT_EQ(kill(beta, SIGKILL), 0);
  const auto killed = Clock::now();
  const bool gone = monitor.WaitUntil(
      [](const std::vector<dds::ServiceStatusEntry>& e) {
        const auto* b = Find(e, "beta", 0);
        return b != nullptr && !b->alive;
      },
      std::chrono::seconds(20));
  const auto seen_ms = std::chrono::duration_cast<milliseconds>(Clock::now() - killed).count();
  ASSERT_TRUE(gone) << up.output();
  std::printf("killed beta@0 seen gone after %lld ms (lease 1000 ms)\n",
              static_cast<long long>(seen_ms));
  // Bounded generously (lease + discovery slack on a loaded machine); the printed figure is
  // the measurement.
  EXPECT_LT(seen_ms, 10000);
  ASSERT_TRUE(status_during.Wait(milliseconds(20000)).has_value());
  EXPECT_TRUE(std::regex_search(status_during.output(), std::regex(R"(beta\s+0\s+GONE)")))
      << status_during.output();
  EXPECT_TRUE(std::regex_search(status_during.output(), std::regex(R"(alpha\s+1\s+RUNNING)")))
      << status_during.output();
  monitor.Poll();
  EXPECT_TRUE(Find(monitor.Entries(), "alpha", 1)->alive);
  EXPECT_TRUE(Find(monitor.Entries(), "alpha", 2)->alive);

  up.Signal(SIGTERM);
  const auto status = up.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0) << up.output();
  EXPECT_TRUE(ProcessesMentioning(config.string()).empty());
}

TEST(Launcher, ChildrenDieWithTheLauncherEvenOnSigkill) {
  ScratchDir dir("up-kill");
  const auto config = dir.Write("lab.toml", TwoServiceLab());
  Child up({Lvt(), "up", config.string()});
  const std::vector<pid_t> pids = {
      WaitStarted(up, "alpha@1"), WaitStarted(up, "alpha@2"), WaitStarted(up, "beta@0")};
  for (const pid_t pid : pids) ASSERT_GT(pid, 0) << up.output();
  ASSERT_TRUE(up.WaitForOutput(std::regex(R"(\[beta@0\] .*state RUNNING)"), milliseconds(20000)));
  up.Signal(SIGKILL);
  ASSERT_TRUE(up.Wait(milliseconds(20000)).has_value());
  // PR_SET_PDEATHSIG delivers SIGTERM to each child, which then stops within a second.
  EXPECT_TRUE(AllGone(pids, milliseconds(5000)));
  EXPECT_TRUE(ProcessesMentioning(config.string()).empty());
}

TEST(Launcher, RefusesABadConfigWithoutStartingAnything) {
  ScratchDir dir("up-bad");
  std::string text = TwoServiceLab();
  text.replace(text.find("frame_rate_hz = 200.0"), 21, "frame_rate_hz = \"fast\"");
  const auto config = dir.Write("lab.toml", text);
  Child up({Lvt(), "up", config.string()});
  const auto status = up.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 78);
  EXPECT_NE(
      up.output().find(config.string() +
                       ": unit[0].frame_rate_hz: expected a number in (0, 10000], got \"fast\""),
      std::string::npos)
      << up.output();
  EXPECT_EQ(up.output().find("started"), std::string::npos);

  const auto no_exe =
      dir.Write("no-exe.toml", TwoServiceLab("[services.gamma]\ncommand = \"no-such-program\"\n"));
  Child up2({Lvt(), "up", no_exe.string()});
  const auto status2 = up2.Wait(milliseconds(20000));
  ASSERT_TRUE(status2.has_value());
  EXPECT_EQ(*status2, 78);
  EXPECT_NE(up2.output().find("services.gamma.command: no executable \"no-such-program\""),
            std::string::npos)
      << up2.output();
}

TEST(Launcher, GivesUpOnAServiceThatKeepsFailingAndSparesRefusedConfigs) {
  ScratchDir dir("up-fail");
  // alpha fails after 10 ms every time; beta refuses its own key (exit 78): never restarted.
  const std::string text =
      "[lab]\nname = \"failing-lab\"\ndds_domain = 37\n" + Unit(1) +
      "[services.alpha]\ncommand = \"lvt-fixture-service\"\ntick_ms = 2\nexit_after_ms = 10\n"
      "exit_code = 2\n"
      "[services.beta]\ncommand = \"lvt-fixture-service\"\ntick_ms = \"x\"\n";
  const auto config = dir.Write("lab.toml", text);
  Child up({Lvt(), "up", config.string(), "--max-restarts", "2", "--restart-delay-ms", "10"});
  const auto status = up.Wait(milliseconds(30000));
  ASSERT_TRUE(status.has_value()) << up.output();
  EXPECT_EQ(*status, 1) << up.output();
  const std::string& out = up.output();
  EXPECT_NE(out.find("exited with code 2; restarting in 10 ms (restart 1)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("exited with code 2; restarting in 20 ms (restart 2)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("exited with code 2; gave up after 2 restarts in a row"), std::string::npos)
      << out;
  EXPECT_NE(out.find("exited with code 78 (configuration refused), not restarted"),
            std::string::npos)
      << out;
  std::size_t starts = 0;
  for (std::size_t p = 0; (p = out.find("started alpha@0", p)) != std::string::npos; ++p) ++starts;
  EXPECT_EQ(starts, 3u) << out;
  EXPECT_TRUE(ProcessesMentioning(config.string()).empty());
}

TEST(Launcher, DryRunPrintsEveryCommand) {
  ScratchDir dir("up-dry");
  const auto config = dir.Write("lab.toml", TwoServiceLab());
  Child up({Lvt(), "up", config.string(), "--dry-run", "--only", "alpha", "--log-level", "debug"});
  const auto status = up.Wait(milliseconds(20000));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0) << up.output();
  const std::string expected = "alpha@1: " + (BinaryDir() / "bin" / "lvt-fixture-unit").string() +
                               " --config " + config.string() +
                               " --name alpha --instance 1 --log-level debug\n";
  EXPECT_NE(up.output().find(expected), std::string::npos) << up.output();
  EXPECT_NE(up.output().find("alpha@2: "), std::string::npos);
  EXPECT_EQ(up.output().find("beta@"), std::string::npos);
}

}  // namespace
}  // namespace lvt::test
