// fast run --view: a real FCT run observed live over the WebSocket; pause, resume and stop through
// HYDRA's run control; a viewed run gives the same telemetry as one not viewed; /api/run is served
// from snapshots and never holds the run.
#include "fast/view/live.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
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

// GET /api/run?token= of the live view's server: the whole answer (the server closes).
std::string GetDocument(const Server& server) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(server.port());
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  std::string out;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    const std::string req = "GET /api/run?token=" + server.token() +
                            " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(server.port()) +
                            "\r\nConnection: close\r\n\r\n";
    ::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
    char buf[65536];
    for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return out;
}

std::string StatusLine(const std::string& r) {
  return r.substr(0, r.find("\r\n"));
}

YAML::Node Body(const std::string& r) {
  const auto at = r.find("\r\n\r\n");
  return YAML::Load(at == std::string::npos ? "null" : r.substr(at + 4));
}

// A request for the document is held on the server's thread while it builds (on_document_build
// waits): the whole run goes meanwhile, every Observe returning, because the build holds no lock the
// run takes. The held request answers with the snapshot it took (no frame yet: the run had not
// started), a later one with the run's 20 frames.
TEST(LiveView, ADocumentBeingBuiltDoesNotHoldTheRun) {
  const fs::path dir = TestRunDir("held");
  scenario::FormationSpec spec = TestScenario();
  spec.duration_s = 10;
  std::mutex m;
  std::condition_variable cv;
  bool building = false, release = false, ran = false;
  LiveOptions lo;
  lo.pace = 0;
  lo.page = "<html>P</html>";
  lo.on_document_build = [&] {
    std::unique_lock lock(m);
    building = true;
    cv.notify_all();
    cv.wait(lock, [&] { return release; });
  };
  run::RunOptions plain;
  auto live = LiveView::Start(run::Resolve(spec, plain), lo);
  ASSERT_TRUE(live.ok()) << live.error().message;
  LiveView& v = **live;
  std::string held;
  std::thread client([&] { held = GetDocument(v.server()); });
  core::Result<run::RunSummary> result = core::Error{"not run"};
  std::thread runner;
  {
    std::unique_lock lock(m);
    const bool in_flight = cv.wait_for(lock, std::chrono::seconds(10), [&] { return building; });
    EXPECT_TRUE(in_flight) << "the request never reached the document build";
    if (in_flight) {
      lock.unlock();
      runner = std::thread([&] {
        result = run::Run(spec, Observed(dir, &v));
        std::lock_guard l(m);
        ran = true;
        cv.notify_all();
      });
      lock.lock();
      // Far longer than the run takes (about 0.5 s); the old server built under the run's lock,
      // and the run waited here for good.
      EXPECT_TRUE(cv.wait_for(lock, std::chrono::seconds(60), [&] { return ran; }))
          << "the run waited for the document being built";
    }
    release = true;
    cv.notify_all();
  }
  if (runner.joinable()) runner.join();
  client.join();
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_EQ(v.stats().observed, 209);
  EXPECT_EQ(v.stats().doc_frames, 20);
  EXPECT_EQ(StatusLine(held), "HTTP/1.1 200 OK");
  const YAML::Node first = Body(held);
  EXPECT_TRUE(first["live"].as<bool>());
  EXPECT_EQ(first["frames"]["t_s"].size(), 0u);
  // The run is over (its directory not given: the live document with every frame and the summary).
  v.Finish(fs::path(), run::SummaryJson(*result));
  const std::string after = GetDocument(v.server());
  EXPECT_EQ(StatusLine(after), "HTTP/1.1 200 OK");
  const YAML::Node last = Body(after);
  EXPECT_EQ(last["frames"]["t_s"].size(), 20u);
  EXPECT_EQ(last["summary"]["telemetry_sha256"].as<std::string>(), result->telemetry_sha256);
  EXPECT_EQ(v.stats().documents_built, 2);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// /api/run asked for without pause while the run goes: every answer is a document whose frames only
// grow, the run observes every chunk, and a document is built at most once per snapshot.
TEST(LiveView, DocumentAskedForWithoutPauseDuringTheRun) {
  const fs::path dir = TestRunDir("hammer");
  scenario::FormationSpec spec = TestScenario();
  spec.duration_s = 10;
  LiveOptions lo;
  lo.pace = 0;
  lo.page = "<html>P</html>";
  run::RunOptions plain;
  auto live = LiveView::Start(run::Resolve(spec, plain), lo);
  ASSERT_TRUE(live.ok()) << live.error().message;
  LiveView& v = **live;
  std::atomic<bool> done{false};
  int answers = 0, bad = 0;
  std::size_t frames = 0, shrank = 0;
  std::thread client([&] {
    while (!done.load()) {
      const std::string r = GetDocument(v.server());
      ++answers;
      if (StatusLine(r) != "HTTP/1.1 200 OK") {
        ++bad;
        continue;
      }
      const std::size_t n = Body(r)["frames"]["t_s"].size();
      if (n < frames) ++shrank;
      frames = n;
    }
  });
  auto result = run::Run(spec, Observed(dir, &v));
  done = true;
  client.join();
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_EQ(v.stats().observed, 209);
  EXPECT_GE(answers, 1);
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(shrank, 0u);
  EXPECT_LE(frames, 20u);
  const LiveStats st = v.stats();
  EXPECT_GE(st.snapshots, 1);
  EXPECT_LE(st.documents_built, st.snapshots);
  std::printf("%d answers during the run, %lld snapshots, %lld documents built\n", answers,
              static_cast<long long>(st.snapshots), static_cast<long long>(st.documents_built));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace fast::view
