// Ctrl-C of an embedded real-time run (`fast run --mode realtime`, no --processes): exit 130 and a
// whole run directory up to where it stopped: summary.json ended "interrupted" at the simulated
// time reached, an "interrupted" event, each robot's telemetry (100 Hz) as whole rows up to then.
// Real time: run alone (RUN_SERIAL), never beside other tests.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "fast_cli.h"

namespace {

namespace fs = std::filesystem;
using fast::testing::Slurp;

double Number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  return at == std::string::npos ? -1 : std::stod(json.substr(at + key.size() + 4));
}

TEST(RealtimeInterrupt, CtrlCLeavesTheRunDirectoryOfTheRunSoFar) {
  const fs::path d = fast::testing::FreshDir("realtime_interrupt_test", "sigint");
  fs::create_directories(d);
  const fs::path out = d / "run";
  const std::string exe = FAST_EXECUTABLE, scenario = std::string(RUNDIR_TESTDATA) + "/two_robots.yaml";
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open((d / "log").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execl(exe.c_str(), exe.c_str(), "run", scenario.c_str(), "--mode", "realtime", "--duration", "60",
            "--out", out.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // The telemetry files are opened (their header lines written) just before real time starts.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(out / "telemetry/robot2.csv") && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(fs::exists(out / "telemetry/robot2.csv")) << Slurp(d / "log");
  // Real time has to pass for the run to get anywhere: three seconds of it.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 130) << Slurp(d / "log");
  const std::string summary = Slurp(out / "summary.json");
  EXPECT_NE(summary.find("\"ended\": \"interrupted\","), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"mode\": \"realtime\","), std::string::npos) << summary;
  const double at = Number(summary, "duration_s");
  EXPECT_GT(at, 1.0) << summary;
  EXPECT_LT(at, 20.0) << summary;
  EXPECT_NE(Slurp(out / "events.jsonl").find("\"kind\": \"interrupted\""), std::string::npos);
  for (const char* sc : {"robot1", "robot2"}) {
    const std::string csv = Slurp(out / "telemetry" / (std::string(sc) + ".csv"));
    ASSERT_FALSE(csv.empty()) << sc;
    EXPECT_EQ(csv.back(), '\n') << sc;
    // A row every 10 ms up to where it stopped (each robot stops at its own next tick at or past it).
    const auto rows = std::count(csv.begin(), csv.end(), '\n') - 1;
    EXPECT_GE(rows, static_cast<long>(at * 100)) << sc;
    EXPECT_LE(rows, static_cast<long>(at * 100) + 100) << sc;
  }
  EXPECT_NE(summary.find("\"telemetry_sha256\": \""), std::string::npos);
}

}  // namespace
