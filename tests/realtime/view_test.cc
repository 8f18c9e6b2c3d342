// `fast run --view` of real-time runs, embedded and as spacecraft processes: the page's WebSocket
// gets frames of every spacecraft while the wall clock paces the run, the page's pause is refused
// with its reason, its stop ends an embedded real-time run early with a complete run directory, and
// the document of the finished run has a frame every half second of the whole run.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <regex>
#include <string>
#include <thread>

#include "fast_cli.h"

namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace websocket = boost::beast::websocket;
using fast::testing::FreshDir;
using fast::testing::Slurp;

// `fast ARGS` in the background, stdout and stderr to `log`.
pid_t StartFast(const std::string& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string cmd =
        "exec " + std::string(FAST_EXECUTABLE) + " " + args + " > " + log.string() + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), nullptr);
    ::_exit(127);
  }
  return pid;
}

int Wait(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

struct Url {
  std::uint16_t port = 0;
  std::string token;
};

// The "viewer: http://127.0.0.1:PORT/?token=T" line, once printed (30 s at most).
Url WaitForUrl(const fs::path& log) {
  const std::regex re(R"(viewer: http://127\.0\.0\.1:(\d+)/\?token=([0-9a-f]+))");
  for (int i = 0; i < 300; ++i) {
    std::smatch m;
    const std::string text = Slurp(log);
    if (std::regex_search(text, m, re)) return {static_cast<std::uint16_t>(std::stoi(m[1])), m[2]};
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return {};
}

class Ws {
 public:
  explicit Ws(const Url& u) : ws_(ioc_) {
    ws_.next_layer().connect({asio::ip::make_address("127.0.0.1"), u.port});
    const std::string origin = "http://127.0.0.1:" + std::to_string(u.port);
    ws_.set_option(websocket::stream_base::decorator(
        [origin](websocket::request_type& req) { req.set(boost::beast::http::field::origin, origin); }));
    ws_.handshake("127.0.0.1:" + std::to_string(u.port), "/ws?token=" + u.token);
    ws_.text(true);
  }
  // The next message of `type` (others skipped); null once the stream ends.
  YAML::Node Next(const std::string& type) {
    for (;;) {
      buf_.consume(buf_.size());
      boost::beast::error_code ec;
      ws_.read(buf_, ec);
      if (ec) return YAML::Node();
      const YAML::Node n = YAML::Load(boost::beast::buffers_to_string(buf_.data()));
      if (n["type"] && n["type"].as<std::string>() == type) return n;
    }
  }
  void Send(const std::string& s) { ws_.write(asio::buffer(s)); }

 private:
  asio::io_context ioc_;
  websocket::stream<asio::ip::tcp::socket> ws_;
  boost::beast::flat_buffer buf_;
};

// "viewer: N frames sent (...), M document frames".
std::pair<int, int> ViewerCounts(const std::string& log) {
  std::smatch m;
  const std::regex re(
      R"(viewer: (\d+) frames sent \([0-9.]+ per second of wall time\), (\d+) document frames)");
  if (!std::regex_search(log, m, re)) return {-1, -1};
  return {std::stoi(m[1]), std::stoi(m[2])};
}

// A live view of a 6 s real-time FCT run: frames of all three robots while it runs, pause refused
// with `why`, and in the end a frame every 0.5 s of the run in its document.
void ExpectAFollowingView(const std::string& extra, const std::string& why) {
  const fs::path dir = FreshDir("fast_rtview", extra.empty() ? "embedded" : "processes");
  const fs::path log = dir.string() + ".log";
  const pid_t pid = StartFast("run " FAST_SCENARIOS "/fct.yaml --mode realtime --duration 6 --view " + extra +
                                  " --out " + dir.string(),
                              log);
  const Url url = WaitForUrl(log);
  ASSERT_NE(url.port, 0) << Slurp(log);
  {
    Ws ws(url);
    const YAML::Node f = ws.Next("frame");
    ASSERT_TRUE(f) << Slurp(log);
    ASSERT_EQ(f["spacecraft"].size(), 3u) << Slurp(log);
    // Each robot where it is: the first bodies apart (a frame of default poses would not be).
    const auto p0 = f["spacecraft"][0]["bodies"][0]["position_m"].as<std::vector<double>>();
    for (std::size_t i = 1; i < 3; ++i) {
      const auto pi = f["spacecraft"][i]["bodies"][0]["position_m"].as<std::vector<double>>();
      ASSERT_EQ(pi.size(), 3u);
      EXPECT_GT(std::hypot(pi[0] - p0[0], pi[1] - p0[1]), 0.5) << i;
    }
    ws.Send(R"({"type": "control", "command": "pause"})");
    const YAML::Node e = ws.Next("error");
    ASSERT_TRUE(e);
    EXPECT_EQ(e["message"].as<std::string>(), why);
    // The run goes on: later frames come, later in simulated time.
    const YAML::Node g = ws.Next("frame");
    ASSERT_TRUE(g);
    EXPECT_GT(g["sim_s"].as<double>(), f["sim_s"].as<double>());
  }
  ASSERT_EQ(Wait(pid), 0) << Slurp(log);
  const std::string text = Slurp(log);
  const auto [sent, doc] = ViewerCounts(text);
  // Rows every 0.1 s: at most one new frame per row; the document at 0, 0.5, ..., 5.5 s.
  EXPECT_GE(sent, 30) << text;
  EXPECT_LE(sent, 61) << text;
  EXPECT_EQ(doc, 12) << text;
  const YAML::Node sum = YAML::LoadFile((dir / "summary.json").string());
  EXPECT_EQ(sum["mode"].as<std::string>(), "realtime");
  EXPECT_EQ(sum["duration_s"].as<double>(), 6);
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::remove(log, ec);
}

TEST(RealtimeView, ALiveViewFollowsAnEmbeddedRealTimeRunAndRefusesToPauseIt) {
  ExpectAFollowingView("", "a real-time run cannot pause (the wall clock goes on); stop ends it");
}

TEST(RealtimeView, ALiveViewFollowsSpacecraftProcessesInRealTime) {
  ExpectAFollowingView("--processes --fsw-processes",
                       "a run of spacecraft processes cannot pause; stop ends it");
}

TEST(RealtimeView, ThePagesStopEndsARealTimeRunEarlyWithACompleteRunDirectory) {
  const fs::path dir = FreshDir("fast_rtview", "stop");
  const fs::path log = dir.string() + ".log";
  const pid_t pid = StartFast(
      "run " FAST_SCENARIOS "/fct.yaml --mode realtime --duration 60 --view --out " + dir.string(), log);
  const Url url = WaitForUrl(log);
  ASSERT_NE(url.port, 0) << Slurp(log);
  const auto t0 = std::chrono::steady_clock::now();
  {
    Ws ws(url);
    for (;;) {
      const YAML::Node f = ws.Next("frame");
      ASSERT_TRUE(f) << Slurp(log);
      if (f["sim_s"].as<double>() >= 2) break;
    }
    ws.Send(R"({"type": "control", "command": "stop"})");
  }
  ASSERT_EQ(Wait(pid), 0) << Slurp(log);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(wall, 30) << "the stop did not end the run";
  const YAML::Node sum = YAML::LoadFile((dir / "summary.json").string());
  const double ran = sum["duration_s"].as<double>();
  EXPECT_GE(ran, 2);
  EXPECT_LT(ran, 30);
  const std::string events = Slurp(dir / "events.jsonl");
  EXPECT_NE(events.find("\"kind\": \"stopped\""), std::string::npos) << events.substr(0, 2000);
  // Every spacecraft's telemetry up to where it stopped (rows every 0.1 s from 0).
  for (const char* r : {"robot1", "robot2", "robot3"}) {
    const std::string csv = Slurp(dir / "telemetry" / (std::string(r) + ".csv"));
    const auto lines = std::count(csv.begin(), csv.end(), '\n');
    EXPECT_NEAR(static_cast<double>(lines - 1), ran * 10, 2) << r;
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::remove(log, ec);
}

}  // namespace
