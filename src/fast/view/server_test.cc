// The viewer's server over loopback, with raw sockets: its page and document only, 404 for every
// other path (traversal, encoded, absolute URIs), 400 for what is not HTTP (and it goes on), 127.0.0.1
// only by default, the WebSocket stream; only its own Host names, its own origins and its token are
// let in; out of descriptors, it waits rather than spins and serves again once one is free.
#include "fast/view/server.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <string>
#include <thread>
#include <vector>

namespace fast::view {
namespace {

// Connects to 127.0.0.1:port (or `ip`), sends `request`, reads to the end (the server closes).
std::string Exchange(std::uint16_t port, const std::string& request, const char* ip = "127.0.0.1") {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  ::inet_pton(AF_INET, ip, &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    ::close(fd);
    return std::string("connect: ") + std::strerror(e);
  }
  std::size_t off = 0;
  while (off < request.size()) {
    const ssize_t n = ::send(fd, request.data() + off, request.size() - off, MSG_NOSIGNAL);
    if (n <= 0) break;
    off += static_cast<std::size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);  // all of it: the server sees the end after the request
  std::string out;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return out;
}

// GET `target` with `headers` (each ending in \r\n), Host 127.0.0.1:port unless they name one.
std::string Get(std::uint16_t port, const std::string& target, const std::string& headers = "") {
  const bool host = headers.rfind("Host:", 0) == 0 || headers.find("\r\nHost:") != std::string::npos;
  return Exchange(port, "GET " + target + " HTTP/1.1\r\n" +
                            (host ? "" : "Host: 127.0.0.1:" + std::to_string(port) + "\r\n") + headers +
                            "Connection: close\r\n\r\n");
}

// A WebSocket upgrade of `target` with `headers` (Host and Origin among them, or not).
std::string Upgrade(std::uint16_t port, const std::string& target, const std::string& headers) {
  return Exchange(port, "GET " + target +
                            " HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
                            headers + "\r\n");
}

std::string StatusLine(const std::string& response) {
  return response.substr(0, response.find("\r\n"));
}

std::string Body(const std::string& response) {
  const auto at = response.find("\r\n\r\n");
  return at == std::string::npos ? "" : response.substr(at + 4);
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ServerOptions o;
    o.page = [] { return std::make_shared<const std::string>("<html>PAGE</html>"); };
    o.document = [] { return std::make_shared<const std::string>(R"({"format": "fast-run-view/1"})"); };
    o.on_connect = [] { return std::string(R"({"type": "state", "run_state": "running", "t_s": 0})"); };
    o.on_message = [](const std::string& m) { return "echo " + m; };
    auto s = Server::Start(std::move(o));
    ASSERT_TRUE(s.ok()) << s.error().message;
    server_ = std::move(*s);
    port_ = std::to_string(server_->port());
    host_ = "Host: 127.0.0.1:" + port_ + "\r\n";
    origin_ = "Origin: http://127.0.0.1:" + port_ + "\r\n";
    q_ = "?token=" + server_->token();
  }
  std::unique_ptr<Server> server_;
  std::string port_, host_, origin_, q_;  // "?token=..."
};

TEST(Route, OnlyItsOwnTargets) {
  EXPECT_EQ(Route("/"), "/");
  EXPECT_EQ(Route("/index.html"), "/");
  EXPECT_EQ(Route("/?t=3"), "/");
  EXPECT_EQ(Route("/api/run"), "/api/run");
  EXPECT_EQ(Route("/ws"), "/ws");
  for (const char* bad : {"", "/..", "/../etc/passwd", "/%2e%2e/etc/passwd", "/api/run/../../etc/passwd",
                          "//etc/passwd", "http://127.0.0.1/etc/passwd", "/viewer.html", "/api", "/api/run/",
                          "*", "/index.html/..", "\\..\\etc\\passwd", "/%2F..%2Fetc"})
    EXPECT_EQ(Route(bad), "") << bad;
}

TEST_F(ServerTest, PageAndDocument) {
  EXPECT_EQ(server_->url(), "http://127.0.0.1:" + port_ + "/" + q_);
  const std::string page = Get(server_->port(), "/" + q_);
  EXPECT_EQ(StatusLine(page), "HTTP/1.1 200 OK");
  EXPECT_NE(page.find("Content-Type: text/html; charset=utf-8\r\n"), std::string::npos);
  EXPECT_EQ(Body(page), "<html>PAGE</html>");
  const std::string doc = Get(server_->port(), "/api/run" + q_);
  EXPECT_EQ(StatusLine(doc), "HTTP/1.1 200 OK");
  EXPECT_NE(doc.find("Content-Type: application/json\r\n"), std::string::npos);
  EXPECT_EQ(Body(doc), R"({"format": "fast-run-view/1"})");
  const std::string head =
      Exchange(server_->port(), "HEAD /api/run" + q_ + " HTTP/1.1\r\n" + host_ + "Connection: close\r\n\r\n");
  EXPECT_EQ(StatusLine(head), "HTTP/1.1 200 OK");
  EXPECT_NE(head.find("Content-Length: 29\r\n"), std::string::npos);
  EXPECT_EQ(Body(head), "");
  // Two requests on one connection (keep-alive).
  const std::string two =
      Exchange(server_->port(), "GET /" + q_ + " HTTP/1.1\r\n" + host_ + "\r\nGET /api/run" + q_ +
                                    " HTTP/1.1\r\n" + host_ + "Connection: close\r\n\r\n");
  EXPECT_NE(two.find("PAGE"), std::string::npos);
  EXPECT_NE(two.find("fast-run-view/1"), std::string::npos);
  EXPECT_EQ(server_->counters().requests, 5);
}

TEST_F(ServerTest, EverythingElseIsNotFound) {
  const char* targets[] = {"/../etc/passwd",
                           "/%2e%2e/%2e%2e/etc/passwd",
                           "/%2E%2E%2Fetc%2Fpasswd",
                           "/api/run/../../../etc/passwd",
                           "/..%2f..%2fetc%2fpasswd",
                           "//etc/passwd",
                           "http://127.0.0.1/etc/passwd",
                           "http://127.0.0.1/",
                           "/etc/passwd",
                           "/scenario.resolved.yaml",
                           "/telemetry/robot1.csv",
                           "/ws/../../etc/passwd",
                           "*"};
  for (const char* t : targets) {
    const std::string r = Get(server_->port(), t);
    EXPECT_EQ(StatusLine(r), "HTTP/1.1 404 Not Found") << t;
    EXPECT_EQ(Body(r), "not found\n") << t;
  }
  EXPECT_EQ(server_->counters().not_found, static_cast<std::int64_t>(std::size(targets)));
  // Other methods.
  const std::string post = Exchange(server_->port(), "POST /api/run" + q_ + " HTTP/1.1\r\n" + host_ +
                                                         "Content-Length: 2\r\nConnection: close\r\n\r\n{}");
  EXPECT_EQ(StatusLine(post), "HTTP/1.1 405 Method Not Allowed");
  EXPECT_EQ(server_->counters().bad_method, 1);
  // /ws without the upgrade is a plain GET of nothing served.
  EXPECT_EQ(StatusLine(Get(server_->port(), "/ws" + q_)), "HTTP/1.1 404 Not Found");
}

TEST_F(ServerTest, MalformedRequestsAreCountedAndItGoesOn) {
  const std::string garbage[] = {
      "GARBAGE\r\n\r\n",
      "GET /\r\n\r\n",
      std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11) + "\r\n\r\n",  // a TLS hello
      "GET / HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n",
      "GET / HTTP/1.1\r\nX: " + std::string(20000, 'a') + "\r\n\r\n",  // over the header limit
      "GET / HTTP/1.1\r\nHost: x\r\nContent-Length: 100000\r\n\r\n",   // over the body limit
  };
  for (const auto& g : garbage)
    EXPECT_EQ(StatusLine(Exchange(server_->port(), g)), "HTTP/1.1 400 Bad Request");
  EXPECT_EQ(server_->counters().malformed, static_cast<std::int64_t>(std::size(garbage)));
  // A request cut short is malformed too; then a good request.
  EXPECT_EQ(StatusLine(Exchange(server_->port(), "GET / HTT")), "HTTP/1.1 400 Bad Request");
  EXPECT_EQ(server_->counters().malformed, static_cast<std::int64_t>(std::size(garbage)) + 1);
  EXPECT_EQ(StatusLine(Get(server_->port(), "/" + q_)), "HTTP/1.1 200 OK");
  // A connection that says nothing and closes is no request at all.
  EXPECT_EQ(Exchange(server_->port(), ""), "");
  EXPECT_EQ(server_->counters().malformed, static_cast<std::int64_t>(std::size(garbage)) + 1);
}

// A local IPv4 address other than loopback (none: the test cannot tell).
std::string NonLoopbackAddress() {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return "";
  std::string out;
  for (ifaddrs* i = list; i && out.empty(); i = i->ifa_next) {
    if (!i->ifa_addr || i->ifa_addr->sa_family != AF_INET) continue;
    const auto* a = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
    if ((ntohl(a->sin_addr.s_addr) >> 24) == 127) continue;
    char buf[INET_ADDRSTRLEN];
    ::inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
    out = buf;
  }
  ::freeifaddrs(list);
  return out;
}

TEST_F(ServerTest, LoopbackOnlyByDefault) {
  const std::string other = NonLoopbackAddress();
  if (other.empty()) GTEST_SKIP() << "no non-loopback IPv4 address on this host";
  EXPECT_EQ(Get(server_->port(), "/" + q_).substr(0, 15), "HTTP/1.1 200 OK");
  EXPECT_EQ(
      Exchange(server_->port(), "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", other.c_str()),
      "connect: Connection refused")
      << other;
  // Given that address, it answers there.
  ServerOptions o;
  o.address = other;
  o.page = [] { return std::make_shared<const std::string>("P"); };
  auto s = Server::Start(std::move(o));
  ASSERT_TRUE(s.ok()) << s.error().message;
  const std::string hostport = other + ":" + std::to_string((*s)->port());
  EXPECT_EQ(StatusLine(Exchange((*s)->port(),
                                "GET /?token=" + (*s)->token() + " HTTP/1.1\r\nHost: " + hostport +
                                    "\r\nConnection: close\r\n\r\n",
                                other.c_str())),
            "HTTP/1.1 200 OK");
}

// Every local interface address (IPv6 in brackets, link-local left out), loopback included.
std::vector<std::string> LocalAddressesAsHosts() {
  ifaddrs* list = nullptr;
  std::vector<std::string> out;
  if (::getifaddrs(&list) != 0) return out;
  for (ifaddrs* i = list; i; i = i->ifa_next) {
    if (!i->ifa_addr) continue;
    char buf[INET6_ADDRSTRLEN] = {};
    if (i->ifa_addr->sa_family == AF_INET) {
      ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr, buf, sizeof buf);
      out.emplace_back(buf);
    } else if (i->ifa_addr->sa_family == AF_INET6) {
      const auto* a6 = reinterpret_cast<const sockaddr_in6*>(i->ifa_addr);
      if (IN6_IS_ADDR_LINKLOCAL(&a6->sin6_addr)) continue;
      ::inet_ntop(AF_INET6, &a6->sin6_addr, buf, sizeof buf);
      out.push_back("[" + std::string(buf) + "]");
    }
  }
  ::freeifaddrs(list);
  return out;
}

// Listening on every address (asked for), the server answers to each local address as Host, and to
// the address it was given, but still to no other name.
TEST(ServerStart, OnEveryAddressItAnswersToEachLocalAddress) {
  ServerOptions o;
  o.address = "0.0.0.0";
  o.document = [] { return std::make_shared<const std::string>("D"); };
  auto s = Server::Start(std::move(o));
  ASSERT_TRUE(s.ok()) << s.error().message;
  const std::uint16_t port = (*s)->port();
  const std::string target = "/api/run?token=" + (*s)->token();
  std::vector<std::string> hosts = LocalAddressesAsHosts();
  ASSERT_NE(std::find(hosts.begin(), hosts.end(), "127.0.0.1"), hosts.end());
  hosts.push_back("0.0.0.0");
  for (const auto& h : hosts)
    EXPECT_EQ(StatusLine(Get(port, target, "Host: " + h + ":" + std::to_string(port) + "\r\n")),
              "HTTP/1.1 200 OK")
        << h;
  EXPECT_EQ(StatusLine(Get(port, target, "Host: attacker.example:" + std::to_string(port) + "\r\n")),
            "HTTP/1.1 403 Forbidden");
  EXPECT_EQ((*s)->counters().bad_host, 1);
}

TEST(ServerStart, BadAddressAndBusyPort) {
  ServerOptions o;
  o.address = "not-an-address";
  auto s = Server::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "'not-an-address' is not an IP address");
  ServerOptions a;
  auto first = Server::Start(a);
  ASSERT_TRUE(first.ok());
  ServerOptions b;
  b.port = (*first)->port();
  auto second = Server::Start(b);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.error().message.rfind("cannot listen on 127.0.0.1:", 0), 0u) << second.error().message;
}

// A page of another site whose name resolves to 127.0.0.1 (DNS rebinding) sends its own name as
// Host: refused on every path, before the token is looked at.
TEST_F(ServerTest, HostOtherThanItsOwnIsForbiddenOnEveryPath) {
  const std::string bad_hosts[] = {"attacker.example:" + port_,
                                   "attacker.example",
                                   "127.0.0.1",  // no port: another server's (80)
                                   "127.0.0.1:1",
                                   "localhost.attacker.example:" + port_,
                                   "127.0.0.1:" + port_ + ".attacker.example",
                                   "127.0.0.1:" + port_ + "@attacker.example",
                                   ""};
  const std::string kBody = "forbidden: Host is not this server's\n";
  std::int64_t refused = 0;
  for (const auto& h : bad_hosts) {
    const std::string host = "Host: " + h + "\r\n";
    for (const std::string& target : std::vector<std::string>{"/" + q_, "/api/run" + q_, "/etc/passwd"}) {
      const std::string r = Get(server_->port(), target, host);
      EXPECT_EQ(StatusLine(r), "HTTP/1.1 403 Forbidden") << h << " " << target;
      EXPECT_EQ(Body(r), kBody) << h << " " << target;
      ++refused;
    }
    const std::string ws = Upgrade(server_->port(), "/ws" + q_, host + "Origin: http://" + h + "\r\n");
    EXPECT_EQ(StatusLine(ws), "HTTP/1.1 403 Forbidden") << h;
    EXPECT_EQ(Body(ws), kBody) << h;
    ++refused;
  }
  // No Host at all (HTTP/1.0).
  const std::string none = Exchange(server_->port(), "GET /" + q_ + " HTTP/1.0\r\n\r\n");
  EXPECT_EQ(StatusLine(none), "HTTP/1.0 403 Forbidden");
  ++refused;
  EXPECT_EQ(server_->counters().bad_host, refused);
  EXPECT_EQ(server_->counters().requests, 0);
  EXPECT_EQ(server_->counters().ws_sessions, 0);
  // Its own names, with its port, in any case.
  for (const std::string& h : std::vector<std::string>{"127.0.0.1:" + port_, "localhost:" + port_,
                                                       "LocalHost:" + port_, "[::1]:" + port_}) {
    const std::string host = "Host: " + h + "\r\n";
    EXPECT_EQ(StatusLine(Get(server_->port(), "/api/run" + q_, host)), "HTTP/1.1 200 OK") << h;
    EXPECT_EQ(StatusLine(Upgrade(server_->port(), "/ws" + q_, host + "Origin: http://" + h + "\r\n")),
              "HTTP/1.1 101 Switching Protocols")
        << h;
  }
  EXPECT_EQ(server_->counters().bad_host, refused);
}

TEST_F(ServerTest, WebSocketNeedsItsOwnOrigin) {
  const std::string upgrade = "/ws" + q_;
  const std::pair<std::string, std::string> refused[] = {
      {"", "forbidden: a WebSocket without Origin\n"},
      {"Origin: http://evil.example\r\n", "forbidden: another origin\n"},
      {"Origin: null\r\n", "forbidden: another origin\n"},
      {"Origin: https://127.0.0.1:" + port_ + "\r\n", "forbidden: another origin\n"},
      {"Origin: http://127.0.0.1:" + port_ + ".evil.example\r\n", "forbidden: another origin\n"},
      {"Origin: http://127.0.0.1:1\r\n", "forbidden: another origin\n"},
  };
  for (const auto& [origin, body] : refused) {
    const std::string r = Upgrade(server_->port(), upgrade, host_ + origin);
    EXPECT_EQ(StatusLine(r), "HTTP/1.1 403 Forbidden") << origin;
    EXPECT_EQ(Body(r), body) << origin;
  }
  EXPECT_EQ(server_->counters().forbidden, static_cast<std::int64_t>(std::size(refused)));
  EXPECT_EQ(server_->counters().ws_sessions, 0);
  // Another site's request for the document, token or not, is refused too.
  const std::string cross = Get(server_->port(), "/api/run" + q_, "Origin: http://evil.example\r\n");
  EXPECT_EQ(StatusLine(cross), "HTTP/1.1 403 Forbidden");
  EXPECT_EQ(Body(cross), "forbidden: another origin\n");
  EXPECT_EQ(server_->counters().forbidden, static_cast<std::int64_t>(std::size(refused)) + 1);
  // Its own origins.
  EXPECT_EQ(StatusLine(Upgrade(server_->port(), upgrade, host_ + origin_)),
            "HTTP/1.1 101 Switching Protocols");
  EXPECT_EQ(
      StatusLine(Upgrade(server_->port(), upgrade, host_ + "Origin: http://localhost:" + port_ + "\r\n")),
      "HTTP/1.1 101 Switching Protocols");
  EXPECT_EQ(StatusLine(Get(server_->port(), "/api/run" + q_, origin_)), "HTTP/1.1 200 OK");
  EXPECT_EQ(server_->counters().forbidden, static_cast<std::int64_t>(std::size(refused)) + 1);
}

TEST_F(ServerTest, TokenRequired) {
  const std::string& token = server_->token();
  EXPECT_TRUE(std::regex_match(token, std::regex("[0-9a-f]{32}"))) << token;
  auto other = Server::Start(ServerOptions{});
  ASSERT_TRUE(other.ok());
  EXPECT_NE((*other)->token(), token);
  std::string wrong = token;
  wrong.back() = wrong.back() == '0' ? '1' : '0';
  const std::string kBody =
      "forbidden: no token or a wrong one (open the URL fast printed, with its ?token=)\n";
  const std::string cookie = "fast-view-" + port_;
  std::int64_t refused = 0;
  for (const std::string& path : std::vector<std::string>{"/", "/api/run"}) {
    for (const std::string& bad :
         std::vector<std::string>{std::string(""), "?token=", "?token=" + wrong, "?token=" + token.substr(1),
                                  "?token=" + token + "0", "?t=" + token, "?xtoken=" + token}) {
      const std::string r = Get(server_->port(), path + bad);
      EXPECT_EQ(StatusLine(r), "HTTP/1.1 403 Forbidden") << path << bad;
      EXPECT_EQ(Body(r), kBody) << path << bad;
      ++refused;
    }
    for (const std::string& bad :
         std::vector<std::string>{"Cookie: " + cookie + "=" + wrong + "\r\n",
                                  "Cookie: fast-view-1=" + token + "\r\n", "Cookie: " + cookie + "=\r\n"}) {
      EXPECT_EQ(StatusLine(Get(server_->port(), path, bad)), "HTTP/1.1 403 Forbidden") << path << bad;
      ++refused;
    }
    EXPECT_EQ(StatusLine(Get(server_->port(), path + q_)), "HTTP/1.1 200 OK") << path;
    EXPECT_EQ(StatusLine(Get(server_->port(), path + "?x=1&token=" + token)), "HTTP/1.1 200 OK") << path;
    EXPECT_EQ(StatusLine(Get(server_->port(), path, "Cookie: a=b; " + cookie + "=" + token + "; c=d\r\n")),
              "HTTP/1.1 200 OK")
        << path;
  }
  EXPECT_EQ(server_->counters().unauthorized, refused);
  // The page opened with the token gets it as a cookie for its own requests.
  const std::string page = Get(server_->port(), "/" + q_);
  EXPECT_NE(page.find("\r\nSet-Cookie: " + cookie + "=" + token + "; Path=/; HttpOnly; SameSite=Strict\r\n"),
            std::string::npos)
      << page;
  EXPECT_EQ(Get(server_->port(), "/", "Cookie: " + cookie + "=" + token + "\r\n").find("Set-Cookie"),
            std::string::npos);
  EXPECT_EQ(Get(server_->port(), "/api/run" + q_).find("Set-Cookie"), std::string::npos);
  // The WebSocket.
  for (const std::string& bad : std::vector<std::string>{std::string("/ws"), "/ws?token=" + wrong}) {
    const std::string r = Upgrade(server_->port(), bad, host_ + origin_);
    EXPECT_EQ(StatusLine(r), "HTTP/1.1 403 Forbidden") << bad;
    EXPECT_EQ(Body(r), kBody) << bad;
    ++refused;
  }
  EXPECT_EQ(server_->counters().ws_sessions, 0);
  EXPECT_EQ(StatusLine(Upgrade(server_->port(), "/ws" + q_, host_ + origin_)),
            "HTTP/1.1 101 Switching Protocols");
  EXPECT_EQ(StatusLine(Upgrade(server_->port(), "/ws",
                               host_ + origin_ + "Cookie: " + cookie + "=" + token + "\r\n")),
            "HTTP/1.1 101 Switching Protocols");
  EXPECT_EQ(server_->counters().unauthorized, refused);
}

double ProcessCpuSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

int HighestOpenDescriptor() {
  DIR* d = ::opendir("/proc/self/fd");
  int highest = -1;
  for (dirent* e; d && (e = ::readdir(d));)
    if (e->d_name[0] != '.' && std::atoi(e->d_name) != ::dirfd(d))
      highest = std::max(highest, std::atoi(e->d_name));
  if (d) ::closedir(d);
  return highest;
}

// Out of descriptors, accept fails with EMFILE while the connection waits in the backlog and the
// listening socket stays readable. The server waits (10 ms doubling to 250 ms) rather than spin, and
// serves the connection once a descriptor is free.
TEST_F(ServerTest, OutOfDescriptorsItWaitsAndServesAgain) {
  const int client = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(client, 0);
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &old), 0);
  std::vector<int> fillers;
  struct Restore {  // descriptors and the limit back, whatever happens
    rlimit* old;
    std::vector<int>* fillers;
    ~Restore() {
      for (int fd : *fillers) ::close(fd);
      fillers->clear();
      ::setrlimit(RLIMIT_NOFILE, old);
    }
  } restore{&old, &fillers};
  // No descriptor left: the limit just above the highest open one, every free one below taken.
  rlimit low = old;
  low.rlim_cur = static_cast<rlim_t>(HighestOpenDescriptor() + 1);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
  for (;;) {
    const int fd = ::dup(client);
    if (fd < 0) {
      ASSERT_EQ(errno, EMFILE);
      break;
    }
    fillers.push_back(fd);
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(server_->port());
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(::connect(client, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);  // into the backlog
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (server_->counters().accept_errors == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_GE(server_->counters().accept_errors, 1);
  // One second out of descriptors: the process's CPU time (the server's thread; this one sleeps)
  // and the accept attempts. A spin takes a whole core (about 1 s) and tries 10^5 times or more; the
  // back-off tries at 10, 30, 70, 150, 310, 560 and 810 ms after the first (7) and takes well under
  // 10 ms (measured: see docs/reliability.md).
  const std::int64_t e0 = server_->counters().accept_errors;
  const double cpu0 = ProcessCpuSeconds();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const double cpu = ProcessCpuSeconds() - cpu0;
  const std::int64_t attempts = server_->counters().accept_errors - e0;
  std::printf("out of descriptors for 1 s: %.6f s CPU, %lld accept attempts\n", cpu,
              static_cast<long long>(attempts));
  EXPECT_LT(cpu, 0.1);
  EXPECT_GE(attempts, 3);
  EXPECT_LE(attempts, 14);
  // Descriptors free again: the waiting connection is served.
  for (int fd : fillers) ::close(fd);
  fillers.clear();
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &old), 0);
  timeval tv{10, 0};
  ::setsockopt(client, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const std::string request = "GET /api/run" + q_ + " HTTP/1.1\r\n" + host_ + "Connection: close\r\n\r\n";
  ASSERT_EQ(::send(client, request.data(), request.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(request.size()));
  std::string response;
  char buf[4096];
  for (ssize_t n; (n = ::recv(client, buf, sizeof buf, 0)) > 0;)
    response.append(buf, static_cast<std::size_t>(n));
  ::close(client);
  EXPECT_EQ(StatusLine(response), "HTTP/1.1 200 OK");
  EXPECT_EQ(Body(response), R"({"format": "fast-run-view/1"})");
  // And the next connection too.
  EXPECT_EQ(StatusLine(Get(server_->port(), "/api/run" + q_)), "HTTP/1.1 200 OK");
}

TEST_F(ServerTest, WebSocketGreetingRepliesAndBroadcast) {
  namespace asio = boost::asio;
  namespace websocket = boost::beast::websocket;
  asio::io_context ioc;
  asio::ip::tcp::socket sock(ioc);
  sock.connect({asio::ip::make_address("127.0.0.1"), server_->port()});
  websocket::stream<asio::ip::tcp::socket> ws(std::move(sock));
  ws.set_option(websocket::stream_base::decorator([this](websocket::request_type& req) {
    req.set(boost::beast::http::field::origin, "http://127.0.0.1:" + port_);
  }));
  ws.handshake("127.0.0.1:" + port_, "/ws" + q_);
  boost::beast::flat_buffer buf;
  auto next = [&] {
    buf.consume(buf.size());
    ws.read(buf);
    return boost::beast::buffers_to_string(buf.data());
  };
  EXPECT_EQ(next(), R"({"type": "state", "run_state": "running", "t_s": 0})");
  ws.text(true);
  ws.write(asio::buffer(std::string("hello")));
  EXPECT_EQ(next(), "echo hello");
  while (server_->ws_clients() == 0) ::usleep(1000);
  server_->Broadcast("to all");
  EXPECT_EQ(next(), "to all");
  EXPECT_EQ(server_->counters().ws_sessions, 1);
  EXPECT_EQ(server_->counters().ws_messages, 1);
  ws.close(websocket::close_code::normal);
}

}  // namespace
}  // namespace fast::view
