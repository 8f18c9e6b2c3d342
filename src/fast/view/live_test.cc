// fast run --view: a real FCT run observed live over the WebSocket; pause, resume and stop through
// HYDRA's run control; a viewed run gives the same telemetry as one not viewed.
#include "fast/view/live.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <filesystem>
#include <thread>

#include "fast/run/run.h"
#include "test_run.h"

namespace fast::view {
namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace websocket = boost::beast::websocket;

run::RunOptions Observed(const fs::path& dir, LiveView* live) {
  run::RunOptions o;
  o.out_dir = dir;
  o.observe = [live](const run::LiveState& s) { return live->Observe(s.sim_s, s.telemetry, *s.isc); };
  return o;
}

TEST(LiveView, AViewedRunHasTheSameTelemetry) {
  const fs::path plain = TestRunDir("plain"), viewed = TestRunDir("viewed");
  scenario::FormationSpec spec = TestScenario();
  spec.duration_s = 10;
  run::RunOptions o;
  o.out_dir = plain;
  auto a = run::Run(spec, o);
  ASSERT_TRUE(a.ok()) << a.error().message;
  LiveOptions lo;
  lo.pace = 0;  // as fast as it goes
  lo.page = "<html>P</html>";
  auto live = LiveView::Start(run::Resolve(spec, o), lo);
  ASSERT_TRUE(live.ok()) << live.error().message;
  auto b = run::Run(spec, Observed(viewed, live->get()));
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(a->telemetry_sha256, b->telemetry_sha256);
  EXPECT_EQ(a->isc_sent, b->isc_sent);
  // Observed every 48 ms of simulated time (whole 3 ms windows within 50 ms): 209 chunks; the
  // document's frames every 0.5 s at rows every spacecraft has (robot2's clock, 20 ppm slow, has
  // no row at tick 10000 within the 10 s).
  EXPECT_EQ((*live)->stats().observed, 209);
  EXPECT_EQ((*live)->stats().doc_frames, 20);
  EXPECT_GE((*live)->stats().frames_sent, 1);
  std::error_code ec;
  fs::remove_all(plain, ec);
  fs::remove_all(viewed, ec);
}

// A WebSocket client of the live view's server, as its page is: its own Origin and the token.
class Ws {
 public:
  explicit Ws(const Server& server) : ws_(ioc_) {
    const std::string host = "127.0.0.1:" + std::to_string(server.port());
    ws_.next_layer().connect({asio::ip::make_address("127.0.0.1"), server.port()});
    ws_.set_option(websocket::stream_base::decorator([host](websocket::request_type& req) {
      req.set(boost::beast::http::field::origin, "http://" + host);
    }));
    ws_.handshake(host, "/ws?token=" + server.token());
    ws_.text(true);
  }
  YAML::Node Next() {
    buf_.consume(buf_.size());
    ws_.read(buf_);
    last_ = boost::beast::buffers_to_string(buf_.data());
    return YAML::Load(last_);
  }
  void Send(const std::string& s) { ws_.write(asio::buffer(s)); }
  const std::string& last() const { return last_; }

 private:
  asio::io_context ioc_;
  websocket::stream<asio::ip::tcp::socket> ws_;
  boost::beast::flat_buffer buf_;
  std::string last_;
};

TEST(LiveView, FramesPauseResumeStop) {
  const fs::path dir = TestRunDir("live");
  scenario::FormationSpec spec = TestScenario();
  spec.duration_s = 600;  // stopped long before
  LiveOptions lo;
  lo.pace = 20;  // 20x real time
  lo.page = "<html>P</html>";
  run::RunOptions plain;
  auto live = LiveView::Start(run::Resolve(spec, plain), lo);
  ASSERT_TRUE(live.ok()) << live.error().message;
  LiveView& v = **live;
  core::Result<run::RunSummary> result = core::Error{"not run"};
  std::thread runner([&] {
    result = run::Run(spec, Observed(dir, &v));
    v.Finish(result.ok() ? dir : fs::path(), result.ok() ? run::SummaryJson(*result) : "null");
  });
  Ws ws(v.server());
  YAML::Node m = ws.Next();
  EXPECT_EQ(m["type"].as<std::string>(), "state");
  EXPECT_EQ(m["run_state"].as<std::string>(), "running");
  // Frames with increasing time, each with every spacecraft's bodies.
  double last = -1;
  for (int k = 0; k < 8; ++k) {
    m = ws.Next();
    if (m["type"].as<std::string>() != "frame") continue;
    const double t = m["t_s"].as<double>();
    EXPECT_GT(t, last) << ws.last();
    last = t;
    ASSERT_EQ(m["spacecraft"].size(), 3u);
    EXPECT_EQ(m["spacecraft"][0]["bodies"].size(), 3u);
    EXPECT_EQ(m["spacecraft"][0]["thrust"].size(), 16u);
    EXPECT_EQ(m["links_dropping"].size(), 6u);
  }
  ASSERT_GT(last, 0);
  // Pause: the state says so, and time stops.
  ws.Send(R"({"type": "control", "command": "pause"})");
  double paused_at = -1;
  while (paused_at < 0) {
    m = ws.Next();
    if (m["type"].as<std::string>() == "state") {
      EXPECT_EQ(m["run_state"].as<std::string>(), "paused");
      paused_at = m["t_s"].as<double>();
    }
  }
  EXPECT_EQ(v.run_state(), hydra::RunState::kPaused);
  ::usleep(300'000);  // the chunk that ran when it paused ends in the observer
  const auto observed = v.stats().observed;
  ::usleep(300'000);
  EXPECT_EQ(v.stats().observed, observed);  // the run waits in its observer
  ws.Send(R"({"type": "control", "command": "resume"})");
  int between = 0;
  for (;;) {
    m = ws.Next();
    if (m["type"].as<std::string>() == "state") {
      EXPECT_EQ(m["run_state"].as<std::string>(), "running");
      break;
    }
    if (m["type"].as<std::string>() == "frame") {
      // The chunk that was running when the pause came is shown once it resumes: its frame is one
      // chunk (48 ms) past the pause at most, and it may reach the socket before the "running"
      // state does (two threads write to it).
      EXPECT_LE(m["sim_s"].as<double>(), paused_at + 0.048 + 1e-6) << ws.last();
      ++between;
    }
  }
  EXPECT_LE(between, 1);  // at most the frame of the chunk it paused after
  // Running again: time goes past the pause.
  double after = paused_at;
  while (after <= paused_at) {
    m = ws.Next();
    if (m["type"].as<std::string>() == "frame") after = m["sim_s"].as<double>();
  }
  // An unknown command is answered, and changes nothing.
  ws.Send(R"({"type": "control", "command": "explode"})");
  for (;;) {
    m = ws.Next();
    if (m["type"].as<std::string>() == "error") break;
  }
  EXPECT_EQ(m["message"].as<std::string>(), "unknown command 'explode' (pause, resume or stop)");
  // Stop: the run ends early with its run directory written, and the summary comes.
  ws.Send(R"({"type": "control", "command": "stop"})");
  bool stopped = false;
  for (;;) {
    m = ws.Next();
    if (m["type"].as<std::string>() == "state" && m["run_state"].as<std::string>() == "stopped")
      stopped = true;
    if (m["type"].as<std::string>() == "summary") break;
  }
  EXPECT_TRUE(stopped);
  runner.join();
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_LT(result->duration_s, 600);
  EXPECT_GT(result->duration_s, after - 1);
  EXPECT_EQ(m["summary"]["telemetry_sha256"].as<std::string>(), result->telemetry_sha256);
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
  EXPECT_TRUE(fs::exists(dir / "telemetry" / "robot1.csv"));
  EXPECT_TRUE(fs::exists(dir / "isc" / "robot1.csv"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace fast::view
