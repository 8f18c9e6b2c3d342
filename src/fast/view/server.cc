#include "fast/view/server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/random.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <cerrno>
#include <chrono>
#include <deque>
#include <list>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace fast::view {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

std::string Route(std::string_view target) {
  const auto q = target.find('?');
  const std::string_view path = target.substr(0, q);
  if (path == "/" || path == "/index.html") return "/";
  if (path == "/api/run") return "/api/run";
  if (path == "/ws") return "/ws";
  return "";
}

core::Result<std::string> RandomToken() {
  std::array<unsigned char, 16> bytes{};
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = ::getrandom(bytes.data() + got, bytes.size() - got, 0);
    if (n > 0) {
      got += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  if (got < bytes.size()) {  // no getrandom (old kernel, seccomp): the device
    const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    got = 0;
    while (fd >= 0 && got < bytes.size()) {
      const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
      if (n > 0) {
        got += static_cast<std::size_t>(n);
      } else if (!(n < 0 && errno == EINTR)) {
        break;
      }
    }
    if (fd >= 0) ::close(fd);
    if (got < bytes.size())
      return core::Error{"no random bytes for the viewer's token (getrandom, /dev/urandom)"};
  }
  std::string out;
  for (unsigned char b : bytes) out += fmt::format("{:02x}", b);
  return out;
}

namespace {

constexpr std::size_t kMaxQueued = 256;  // messages waiting for a slow WebSocket client
constexpr std::chrono::milliseconds kAcceptBackoffMin{10}, kAcceptBackoffMax{250};

class WsSession;

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

std::string_view View(beast::string_view s) {
  return {s.data(), s.size()};
}

// Equal, in a time that does not depend on where they differ.
bool SameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// The value of the query parameter `name` of a request target (the first), or nullopt.
std::optional<std::string_view> QueryParam(std::string_view target, std::string_view name) {
  const auto q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view part = rest.substr(0, amp);
    if (part.size() > name.size() && part.substr(0, name.size()) == name && part[name.size()] == '=')
      return part.substr(name.size() + 1);
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return std::nullopt;
}

// The value of cookie `name` in the request's Cookie headers, or nullopt.
std::optional<std::string> CookieValue(const http::request<http::string_body>& req, std::string_view name) {
  for (auto it = req.find(http::field::cookie); it != req.end() && it->name() == http::field::cookie; ++it) {
    std::string_view rest = View(it->value());
    while (!rest.empty()) {
      const auto semi = rest.find(';');
      std::string_view part = rest.substr(0, semi);
      while (!part.empty() && part.front() == ' ') part.remove_prefix(1);
      const auto eq = part.find('=');
      if (eq != std::string_view::npos && part.substr(0, eq) == name) return std::string(part.substr(eq + 1));
      if (semi == std::string_view::npos) break;
      rest = rest.substr(semi + 1);
    }
  }
  return std::nullopt;
}

// host:port as a Host header names it (IPv6 in brackets).
std::string HostPort(const std::string& host, std::uint16_t port) {
  const bool v6 = host.find(':') != std::string::npos && host.front() != '[';
  return fmt::format("{}{}{}:{}", v6 ? "[" : "", host, v6 ? "]" : "", port);
}

// Every local interface address (for a server on 0.0.0.0 or ::), link-local IPv6 left out (its
// Host would need a zone).
std::vector<std::string> InterfaceAddresses() {
  std::vector<std::string> out;
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return out;
  for (ifaddrs* i = list; i; i = i->ifa_next) {
    if (!i->ifa_addr) continue;
    char buf[INET6_ADDRSTRLEN] = {};
    if (i->ifa_addr->sa_family == AF_INET) {
      ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr, buf, sizeof buf);
    } else if (i->ifa_addr->sa_family == AF_INET6) {
      const auto* a = reinterpret_cast<const sockaddr_in6*>(i->ifa_addr);
      if (IN6_IS_ADDR_LINKLOCAL(&a->sin6_addr)) continue;
      ::inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
    } else {
      continue;
    }
    out.emplace_back(buf);
  }
  ::freeifaddrs(list);
  return out;
}

}  // namespace

struct Server::Impl {
  explicit Impl(ServerOptions o) : opts(std::move(o)) {}
  ServerOptions opts;
  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::thread thread;
  asio::steady_timer accept_retry{ioc};
  std::chrono::milliseconds accept_backoff{0};
  mutable std::mutex mu;  // counters and sessions
  ServerCounters counters;
  std::list<std::weak_ptr<WsSession>> sessions;
  // Fixed at start.
  std::string token, cookie_name;
  std::vector<std::string> hosts;  // allowed Host values, lower case

  void Count(std::int64_t ServerCounters::*field) {
    std::lock_guard lock(mu);
    ++(counters.*field);
  }
  void Accept();
  bool HostAllowed(std::string_view host) const {
    return std::find(hosts.begin(), hosts.end(), Lower(host)) != hosts.end();
  }
  bool OriginAllowed(std::string_view origin) const {
    const std::string o = Lower(origin);
    return o.rfind("http://", 0) == 0 && HostAllowed(std::string_view(o).substr(7));
  }
  // The token as the query parameter (`from_query` then) or the cookie.
  bool Authorized(const http::request<http::string_body>& req, bool* from_query = nullptr) const {
    if (const auto q = QueryParam(View(req.target()), "token"); q && SameSecret(*q, token)) {
      if (from_query) *from_query = true;
      return true;
    }
    const auto c = CookieValue(req, cookie_name);
    return c && SameSecret(*c, token);
  }
};

namespace {

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(Server::Impl* server, tcp::socket&& socket) : server_(server), ws_(std::move(socket)) {}

  void Run(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(64 * 1024);
    ws_.auto_fragment(false);  // one frame per message
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) { self->OnAccept(ec); });
  }

  // On the server's thread.
  void Send(std::shared_ptr<const std::string> text) {
    if (closed_) return;
    if (queue_.size() >= kMaxQueued) {  // not reading: let it go
      server_->Count(&ServerCounters::ws_dropped);
      closed_ = true;
      beast::get_lowest_layer(ws_).close();
      return;
    }
    queue_.push_back(std::move(text));
    if (queue_.size() == 1 && accepted_) Write();
  }

 private:
  void OnAccept(beast::error_code ec) {
    if (ec) return;
    accepted_ = true;
    server_->Count(&ServerCounters::ws_sessions);
    {
      std::lock_guard lock(server_->mu);
      server_->sessions.push_back(weak_from_this());
    }
    ws_.text(true);
    if (server_->opts.on_connect) {
      std::string hello = server_->opts.on_connect();
      if (!hello.empty()) queue_.push_front(std::make_shared<const std::string>(std::move(hello)));
    }
    if (!queue_.empty()) Write();
    Read();
  }

  void Read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->closed_ = true;
        return;
      }
      self->server_->Count(&ServerCounters::ws_messages);
      const std::string msg = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(self->buffer_.size());
      if (self->server_->opts.on_message) {
        std::string reply = self->server_->opts.on_message(msg);
        if (!reply.empty()) self->Send(std::make_shared<const std::string>(std::move(reply)));
      }
      self->Read();
    });
  }

  void Write() {
    ws_.async_write(asio::buffer(*queue_.front()),
                    [self = shared_from_this()](beast::error_code ec, std::size_t) {
                      if (ec) {
                        self->closed_ = true;
                        return;
                      }
                      self->queue_.pop_front();
                      if (!self->queue_.empty() && !self->closed_) self->Write();
                    });
  }

  Server::Impl* server_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  bool accepted_ = false, closed_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Server::Impl* server, tcp::socket&& socket) : server_(server), stream_(std::move(socket)) {}

  void Read() {
    parser_.emplace();
    parser_->header_limit(8 * 1024);
    parser_->body_limit(8 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->OnRead(ec); });
  }

 private:
  void OnRead(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == asio::error::eof || ec == beast::error::timeout ||
        ec == asio::error::connection_reset || ec == asio::error::operation_aborted) {
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    if (ec) {  // not HTTP (or over the limits): say so and close
      server_->Count(&ServerCounters::malformed);
      auto res = std::make_shared<http::response<http::string_body>>(http::status::bad_request, 11);
      res->set(http::field::content_type, "text/plain");
      res->body() = "bad request\n";
      res->keep_alive(false);
      res->prepare_payload();
      Send(res, true);
      return;
    }
    http::request<http::string_body> req = parser_->release();
    const std::string route = Route(View(req.target()));
    const bool upgrade = route == "/ws" && websocket::is_upgrade(req);
    // A page of another site that resolves its name to loopback (DNS rebinding) sends that name.
    if (!server_->HostAllowed(View(req[http::field::host]))) {
      Refuse(req, &ServerCounters::bad_host, "forbidden: Host is not this server's\n");
      return;
    }
    // Another site's page in the user's browser sends its own origin (cross-site requests and
    // WebSocket hijacking); a browser always sends one on a WebSocket.
    const std::string_view origin = View(req[http::field::origin]);
    if ((upgrade && origin.empty()) || (!origin.empty() && !server_->OriginAllowed(origin))) {
      Refuse(req, &ServerCounters::forbidden,
             origin.empty() ? "forbidden: a WebSocket without Origin\n" : "forbidden: another origin\n");
      return;
    }
    constexpr const char* kNoToken =
        "forbidden: no token or a wrong one (open the URL fast printed, with its ?token=)\n";
    if (upgrade) {
      if (!server_->Authorized(req)) {
        Refuse(req, &ServerCounters::unauthorized, kNoToken);
        return;
      }
      std::make_shared<WsSession>(server_, stream_.release_socket())->Run(std::move(req));
      return;
    }
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(req.version());
    res->keep_alive(req.keep_alive());
    res->set(http::field::server, "fast view");
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    const bool served = route == "/" || route == "/api/run";
    bool from_query = false;
    const bool authorized = served && server_->Authorized(req, &from_query);
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      server_->Count(&ServerCounters::bad_method);
      res->result(http::status::method_not_allowed);
      res->set(http::field::allow, "GET, HEAD");
      res->set(http::field::content_type, "text/plain");
      res->body() = "method not allowed\n";
    } else if (served && !authorized) {
      server_->Count(&ServerCounters::unauthorized);
      res->result(http::status::forbidden);
      res->set(http::field::content_type, "text/plain");
      res->body() = kNoToken;
    } else if (served) {
      // The page's own requests (fetch, WebSocket) carry the token as this cookie.
      if (route == "/" && from_query)
        res->set(http::field::set_cookie,
                 server_->cookie_name + "=" + server_->token + "; Path=/; HttpOnly; SameSite=Strict");
      auto body = route == "/" ? (server_->opts.page ? server_->opts.page() : nullptr)
                               : (server_->opts.document ? server_->opts.document() : nullptr);
      if (!body) {
        res->result(http::status::service_unavailable);
        res->set(http::field::content_type, "text/plain");
        res->body() = "not available\n";
      } else {
        res->result(http::status::ok);
        res->set(http::field::content_type, route == "/" ? "text/html; charset=utf-8" : "application/json");
        res->body() = *body;
      }
    } else {
      server_->Count(&ServerCounters::not_found);
      res->result(http::status::not_found);
      res->set(http::field::content_type, "text/plain");
      res->body() = "not found\n";
    }
    res->prepare_payload();
    if (req.method() == http::verb::head) {
      const auto length = res->body().size();
      res->body().clear();
      res->content_length(length);
    }
    server_->Count(&ServerCounters::requests);
    Send(res, !res->keep_alive());
  }

  // 403 with `body`, counted in `field`; the connection is closed.
  void Refuse(const http::request<http::string_body>& req, std::int64_t ServerCounters::*field,
              const char* body) {
    server_->Count(field);
    auto res = std::make_shared<http::response<http::string_body>>(http::status::forbidden, req.version());
    res->set(http::field::server, "fast view");
    res->set(http::field::content_type, "text/plain");
    res->body() = body;
    res->keep_alive(false);
    res->prepare_payload();
    Send(res, true);
  }

  void Send(std::shared_ptr<http::response<http::string_body>> res, bool close) {
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res, close](beast::error_code ec, std::size_t) {
                        if (ec || close) {
                          beast::error_code ignored;
                          self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                          if (!ec) self->Drain(0);
                          return;
                        }
                        self->Read();
                      });
  }

  // A lingering close: what the client still sends is read and dropped (up to 1 MB or 2 s), so that
  // closing with unread data does not reset the connection before it has read our answer.
  void Drain(std::size_t total) {
    stream_.expires_after(std::chrono::seconds(2));
    stream_.async_read_some(asio::buffer(scratch_),
                            [self = shared_from_this(), total](beast::error_code ec, std::size_t n) {
                              if (!ec && total + n < (1u << 20)) self->Drain(total + n);
                            });
  }
  std::array<char, 4096> scratch_{};

  Server::Impl* server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_{16 * 1024};
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

void Server::Impl::Accept() {
  acceptor.async_accept([self = this](beast::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted || !self->acceptor.is_open()) return;
    if (!ec) {
      self->accept_backoff = std::chrono::milliseconds(0);
      std::make_shared<HttpSession>(self, std::move(socket))->Read();
      self->Accept();
      return;
    }
    // Out of descriptors (EMFILE, ENFILE) or memory: the connection stays in the backlog and the
    // listening socket readable, so trying again at once would spin. Wait, longer each time.
    self->Count(&ServerCounters::accept_errors);
    self->accept_backoff = self->accept_backoff.count() == 0
                               ? kAcceptBackoffMin
                               : std::min(kAcceptBackoffMax, self->accept_backoff * 2);
    self->accept_retry.expires_after(self->accept_backoff);
    self->accept_retry.async_wait([self](beast::error_code e) {
      if (!e && self->acceptor.is_open()) self->Accept();
    });
  });
}

core::Result<std::unique_ptr<Server>> Server::Start(ServerOptions o) {
  std::unique_ptr<Server> s(new Server());
  s->address_ = o.address;
  auto token = RandomToken();
  if (!token.ok()) return token.error();
  s->token_ = *token;
  s->impl_ = std::make_unique<Impl>(std::move(o));
  Impl& im = *s->impl_;
  beast::error_code ec;
  const auto addr = asio::ip::make_address(im.opts.address, ec);
  if (ec) return core::Error{fmt::format("'{}' is not an IP address", im.opts.address)};
  const tcp::endpoint ep(addr, im.opts.port);
  im.acceptor.open(ep.protocol(), ec);
  if (!ec) im.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) im.acceptor.bind(ep, ec);
  if (!ec) im.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    return core::Error{
        fmt::format("cannot listen on {}:{}: {}", im.opts.address, im.opts.port, ec.message())};
  s->port_ = im.acceptor.local_endpoint().port();
  im.token = s->token_;
  im.cookie_name = fmt::format("fast-view-{}", s->port_);  // cookies do not tell ports apart
  std::vector<std::string> names = {"127.0.0.1", "localhost", "::1", addr.to_string()};
  if (addr.is_unspecified())
    for (auto& a : InterfaceAddresses()) names.push_back(std::move(a));
  for (const auto& n : names) {
    im.hosts.push_back(Lower(HostPort(n, s->port_)));
    if (s->port_ == 80) im.hosts.push_back(Lower(n.find(':') != std::string::npos ? "[" + n + "]" : n));
  }
  im.Accept();
  im.thread = std::thread([impl = s->impl_.get()] { impl->ioc.run(); });
  return s;
}

Server::~Server() {
  if (!impl_) return;
  asio::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ec;
    impl->acceptor.close(ec);
  });
  impl_->ioc.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::string Server::url() const {
  const bool v6 = address_.find(':') != std::string::npos;
  return fmt::format("http://{}{}{}:{}/?token={}", v6 ? "[" : "", address_, v6 ? "]" : "", port_, token_);
}

void Server::Broadcast(std::string text) {
  auto msg = std::make_shared<const std::string>(std::move(text));
  asio::post(impl_->ioc, [impl = impl_.get(), msg] {
    std::vector<std::shared_ptr<WsSession>> live;
    {
      std::lock_guard lock(impl->mu);
      for (auto it = impl->sessions.begin(); it != impl->sessions.end();) {
        if (auto p = it->lock()) {
          live.push_back(std::move(p));
          ++it;
        } else {
          it = impl->sessions.erase(it);
        }
      }
    }
    for (auto& p : live) p->Send(msg);
  });
}

std::size_t Server::ws_clients() const {
  std::lock_guard lock(impl_->mu);
  std::size_t n = 0;
  for (const auto& w : impl_->sessions)
    if (!w.expired()) ++n;
  return n;
}

ServerCounters Server::counters() const {
  std::lock_guard lock(impl_->mu);
  return impl_->counters;
}

}  // namespace fast::view
