// The viewer's HTTP and WebSocket server (Boost.Beast over asio, one I/O thread): GET / is the
// page (viewer.html), GET /api/run the run document, /ws the live stream (web/PROTOCOL.md). Every
// other target, "..", percent-encoded or absolute-URI requests included, is 404: it serves its
// page and the run's document, never a file. Methods other than GET and HEAD are 405. A request it
// cannot parse gets 400 and its connection is closed (counted). Binds 127.0.0.1 unless given an
// address.
//
// Who may ask (a browser is the client, and any page open in it may send requests to loopback):
// - Host must be one of the server's own names with its port: 127.0.0.1, localhost, [::1] and the
//   address it listens on (every local interface address when that is 0.0.0.0 or ::). Any other
//   Host is 403 on every path: a DNS-rebinding page (attacker.example resolving to 127.0.0.1) sends
//   its own name.
// - A token, 32 hex digits from getrandom, fresh for every server, is in the URL it prints
//   (http://127.0.0.1:PORT/?token=...). GET /, /api/run and /ws need it, as the query parameter
//   `token` or the cookie `fast-view-PORT` that an authenticated GET / sets (HttpOnly,
//   SameSite=Strict; the page's own fetch and WebSocket carry it); without it, or with another, 403.
// - An Origin header, when present, must be one of the server's own (http:// + an allowed Host): 403
//   otherwise. A /ws upgrade must carry one: a WebSocket without Origin is 403.
// When accept fails (out of descriptors: EMFILE, ENFILE) the server waits before it tries again,
// 10 ms doubling to 250 ms, rather than spin on the readable listening socket; the connection waits
// in the backlog and is served once a descriptor is free.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "fast/core/error.h"

namespace fast::view {

struct ServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 0;  // 0: chosen by the system
  // The page and the document, asked for on every request (on the server's thread).
  std::function<std::shared_ptr<const std::string>()> page;
  std::function<std::shared_ptr<const std::string>()> document;
  // A WebSocket client connected: the message it gets first (empty: none).
  std::function<std::string()> on_connect;
  // A text message from a WebSocket client (on the server's thread); the reply, if any, goes to
  // that client alone.
  std::function<std::string(const std::string&)> on_message;
};

struct ServerCounters {
  std::int64_t requests = 0;       // HTTP requests answered
  std::int64_t not_found = 0;      // 404
  std::int64_t bad_method = 0;     // 405
  std::int64_t malformed = 0;      // unparsable (400, connection closed)
  std::int64_t bad_host = 0;       // Host not the server's own (403)
  std::int64_t forbidden = 0;      // Origin not the server's own, or a WebSocket without one (403)
  std::int64_t unauthorized = 0;   // no token or another one (403)
  std::int64_t accept_errors = 0;  // accept failed (EMFILE, ENFILE, ...): the server waited
  std::int64_t ws_sessions = 0;    // WebSocket connections accepted
  std::int64_t ws_messages = 0;    // messages received from them
  std::int64_t ws_dropped = 0;     // clients dropped for not reading
};

class Server {
 public:
  static core::Result<std::unique_ptr<Server>> Start(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const { return port_; }
  // http://ADDRESS:PORT/?token=TOKEN, the address the page is opened at.
  std::string url() const;
  // The 32 hex digits /ws and /api/run ask for.
  const std::string& token() const { return token_; }
  // Sends a text message to every WebSocket client (any thread).
  void Broadcast(std::string text);
  std::size_t ws_clients() const;
  ServerCounters counters() const;

  struct Impl;

 private:
  Server() = default;
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
  std::string address_;
  std::string token_;
};

// 32 lowercase hex digits from getrandom (or /dev/urandom); an error when neither gives 16 bytes.
core::Result<std::string> RandomToken();

// The target of a request line is one of the server's: "/" (or "/index.html"), "/api/run", "/ws",
// with any query string ignored; "" otherwise.
std::string Route(std::string_view target);

}  // namespace fast::view
