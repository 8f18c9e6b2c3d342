// The viewer's server over loopback, with raw sockets: its page and document only, 404 for every
// other path (traversal, encoded, absolute URIs), 400 for what is not HTTP (and it goes on), 127.0.0.1
// only by default, the WebSocket stream.
#include "fast/view/server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cerrno>
#include <cstring>
#include <string>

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

std::string Get(std::uint16_t port, const std::string& target) {
  return Exchange(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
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
  }
  std::unique_ptr<Server> server_;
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
  EXPECT_EQ(server_->url(), "http://127.0.0.1:" + std::to_string(server_->port()) + "/");
  const std::string page = Get(server_->port(), "/");
  EXPECT_EQ(StatusLine(page), "HTTP/1.1 200 OK");
  EXPECT_NE(page.find("Content-Type: text/html; charset=utf-8\r\n"), std::string::npos);
  EXPECT_EQ(Body(page), "<html>PAGE</html>");
  const std::string doc = Get(server_->port(), "/api/run");
  EXPECT_EQ(StatusLine(doc), "HTTP/1.1 200 OK");
  EXPECT_NE(doc.find("Content-Type: application/json\r\n"), std::string::npos);
  EXPECT_EQ(Body(doc), R"({"format": "fast-run-view/1"})");
  const std::string head =
      Exchange(server_->port(), "HEAD /api/run HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(StatusLine(head), "HTTP/1.1 200 OK");
  EXPECT_NE(head.find("Content-Length: 29\r\n"), std::string::npos);
  EXPECT_EQ(Body(head), "");
  // Two requests on one connection (keep-alive).
  const std::string two = Exchange(server_->port(),
                                   "GET / HTTP/1.1\r\nHost: x\r\n\r\nGET /api/run HTTP/1.1\r\nHost: x\r\n"
                                   "Connection: close\r\n\r\n");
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
  const std::string post =
      Exchange(server_->port(),
               "POST /api/run HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{}");
  EXPECT_EQ(StatusLine(post), "HTTP/1.1 405 Method Not Allowed");
  EXPECT_EQ(server_->counters().bad_method, 1);
  // /ws without the upgrade is a plain GET of nothing served.
  EXPECT_EQ(StatusLine(Get(server_->port(), "/ws")), "HTTP/1.1 404 Not Found");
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
  EXPECT_EQ(StatusLine(Get(server_->port(), "/")), "HTTP/1.1 200 OK");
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
  EXPECT_EQ(Get(server_->port(), "/").substr(0, 15), "HTTP/1.1 200 OK");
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
  EXPECT_EQ(StatusLine(Exchange((*s)->port(), "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
                                other.c_str())),
            "HTTP/1.1 200 OK");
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

TEST_F(ServerTest, WebSocketFromAnotherOriginIsForbidden) {
  const std::string port = std::to_string(server_->port());
  const std::string upgrade =
      "GET /ws HTTP/1.1\r\nHost: 127.0.0.1:" + port +
      "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
      "Sec-WebSocket-Version: 13\r\n";
  EXPECT_EQ(StatusLine(Exchange(server_->port(), upgrade + "Origin: http://evil.example\r\n\r\n")),
            "HTTP/1.1 403 Forbidden");
  EXPECT_EQ(server_->counters().forbidden, 1);
  EXPECT_EQ(StatusLine(Exchange(server_->port(), upgrade + "Origin: http://127.0.0.1:" + port + "\r\n\r\n")),
            "HTTP/1.1 101 Switching Protocols");
  EXPECT_EQ(server_->counters().forbidden, 1);
}

TEST_F(ServerTest, WebSocketGreetingRepliesAndBroadcast) {
  namespace asio = boost::asio;
  namespace websocket = boost::beast::websocket;
  asio::io_context ioc;
  asio::ip::tcp::socket sock(ioc);
  sock.connect({asio::ip::make_address("127.0.0.1"), server_->port()});
  websocket::stream<asio::ip::tcp::socket> ws(std::move(sock));
  ws.handshake("127.0.0.1", "/ws");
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
