// The commands: fast run writes report.html (the document inlined) and isc/<sender>.csv;
// fast view --export writes the run document; fast view serves it and prints its address (with its
// token, which the document needs); bad input gives a clear error.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "fast/view/document.h"
#include "fast/view/report.h"
#include "test_run.h"

namespace fast::view {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs a shell command; its stdout and stderr together, and its exit status.
std::pair<int, std::string> Shell(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

// The status line of the answer to GET `target` from 127.0.0.1:port.
std::string StatusOf(int port, const std::string& target) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  std::string out;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    const std::string req = "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                            "\r\nConnection: close\r\n\r\n";
    ::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
    char buf[4096];
    for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return out.substr(0, out.find("\r\n"));
}

TEST(Commands, RunWritesTheReportAndViewExportsTheDocument) {
  const fs::path dir = TestRunDir("cmd");
  const auto [rc, out] =
      Shell(std::string(FAST_EXECUTABLE) + " run " FAST_SOURCE_DIR "/scenarios/fct.yaml --duration 3 --out " +
            dir.string());
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("report: " + (dir / "report.html").string()), std::string::npos) << out;
  for (const char* f : {"report.html", "isc/robot1.csv", "isc/robot2.csv", "isc/robot3.csv"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  auto doc = BuildDocument(dir);
  ASSERT_TRUE(doc.ok()) << doc.error().message;
  const std::string report = Slurp(dir / "report.html");
  EXPECT_NE(
      report.find("<script type=\"application/json\" id=\"fast-run\">" + EscapeForScript(*doc) + "</script>"),
      std::string::npos);
  const fs::path json = dir / "doc.json";
  const auto [rc2, out2] =
      Shell(std::string(FAST_EXECUTABLE) + " view " + dir.string() + " --export " + json.string());
  ASSERT_EQ(rc2, 0) << out2;
  EXPECT_EQ(
      out2.rfind("wrote " + json.string() + ": " + std::to_string(doc->size()) + " bytes, 7 frames, ", 0), 0u)
      << out2;
  EXPECT_EQ(Slurp(json), *doc);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(Commands, ViewServesAndPrintsItsAddress) {
  const fs::path dir = TestRunDir("cmdview");
  ASSERT_TRUE(MakeTestRun(dir).ok());
  const fs::path log = dir / "view.log";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::freopen(log.c_str(), "w", stdout);
    ::execl(FAST_EXECUTABLE, FAST_EXECUTABLE, "view", dir.c_str(), nullptr);
    ::_exit(127);
  }
  std::string first;
  for (int i = 0; i < 600 && first.empty(); ++i) {  // up to a minute for the document
    const std::string text = Slurp(log);
    if (text.find('\n') != std::string::npos) first = text.substr(0, text.find('\n'));
    if (first.empty()) ::usleep(100'000);
  }
  std::smatch m;
  const bool url =
      std::regex_match(first, m, std::regex(R"(viewer: http://127\.0\.0\.1:(\d+)/\?token=([0-9a-f]{32}))"));
  if (url) {
    const int port = std::stoi(m[1]);
    EXPECT_EQ(StatusOf(port, "/api/run?token=" + m[2].str()), "HTTP/1.1 200 OK");
    EXPECT_EQ(StatusOf(port, "/api/run"), "HTTP/1.1 403 Forbidden");
  }
  ::kill(pid, SIGINT);
  int st = 0;
  ::waitpid(pid, &st, 0);
  if (!ViewerBuilt()) {
    EXPECT_EQ(WEXITSTATUS(st), 1);
  } else {
    EXPECT_TRUE(url) << first;
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(Commands, ViewOfWhatIsNotARunDirectory) {
  const fs::path dir = TestRunDir("empty");
  fs::create_directories(dir);
  const auto [rc, out] =
      Shell(std::string(FAST_EXECUTABLE) + " view " + dir.string() + " --export /dev/null");
  EXPECT_EQ(rc, 1);
  EXPECT_EQ(out,
            "fast view: " + dir.string() + ": no scenario.resolved.yaml (not a run directory of fast run)\n");
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace fast::view
