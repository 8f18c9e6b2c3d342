#include "fast/view/server.h"

#include <fmt/format.h>

#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <deque>
#include <list>
#include <mutex>
#include <optional>
#include <thread>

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

namespace {

constexpr std::size_t kMaxQueued = 256;  // messages waiting for a slow WebSocket client

class WsSession;

}  // namespace

struct Server::Impl {
  explicit Impl(ServerOptions o) : opts(std::move(o)) {}
  ServerOptions opts;
  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::thread thread;
  mutable std::mutex mu;  // counters and sessions
  ServerCounters counters;
  std::list<std::weak_ptr<WsSession>> sessions;

  void Count(std::int64_t ServerCounters::*field) {
    std::lock_guard lock(mu);
    ++(counters.*field);
  }
  void Accept();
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
    const std::string route = Route(std::string_view(req.target().data(), req.target().size()));
    if (route == "/ws" && websocket::is_upgrade(req)) {
      // Only the page we served may drive the run: a browser sends the page's origin, and another
      // site's page (cross-site WebSocket hijacking) has another one.
      const auto origin = req[http::field::origin];
      const std::string own = "http://" + std::string(req[http::field::host]);
      if (origin.empty() || std::string_view(origin.data(), origin.size()) == own) {
        std::make_shared<WsSession>(server_, stream_.release_socket())->Run(std::move(req));
        return;
      }
      server_->Count(&ServerCounters::forbidden);
      auto res = std::make_shared<http::response<http::string_body>>(http::status::forbidden, req.version());
      res->set(http::field::content_type, "text/plain");
      res->body() = "forbidden: another origin\n";
      res->keep_alive(false);
      res->prepare_payload();
      Send(res, true);
      return;
    }
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(req.version());
    res->keep_alive(req.keep_alive());
    res->set(http::field::server, "fast view");
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      server_->Count(&ServerCounters::bad_method);
      res->result(http::status::method_not_allowed);
      res->set(http::field::allow, "GET, HEAD");
      res->set(http::field::content_type, "text/plain");
      res->body() = "method not allowed\n";
    } else if (route == "/" || route == "/api/run") {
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
    if (!ec) std::make_shared<HttpSession>(self, std::move(socket))->Read();
    self->Accept();
  });
}

core::Result<std::unique_ptr<Server>> Server::Start(ServerOptions o) {
  std::unique_ptr<Server> s(new Server());
  s->address_ = o.address;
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
  return fmt::format("http://{}{}{}:{}/", v6 ? "[" : "", address_, v6 ? "]" : "", port_);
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
