// The viewer's HTTP and WebSocket server (Boost.Beast over asio, one I/O thread): GET / is the
// page (viewer.html), GET /api/run the run document, /ws the live stream (web/PROTOCOL.md). Every
// other target, "..", percent-encoded or absolute-URI requests included, is 404: it serves its
// page and the run's document, never a file. Methods other than GET and HEAD are 405. A request it
// cannot parse gets 400 and its connection is closed (counted). A WebSocket upgrade whose Origin is
// not the server's own (another site's page in the user's browser) is 403. Binds 127.0.0.1 unless
// given an address.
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
  std::int64_t requests = 0;     // HTTP requests answered
  std::int64_t not_found = 0;    // 404
  std::int64_t bad_method = 0;   // 405
  std::int64_t malformed = 0;    // unparsable (400, connection closed)
  std::int64_t forbidden = 0;    // WebSocket upgrades from another origin (403)
  std::int64_t ws_sessions = 0;  // WebSocket connections accepted
  std::int64_t ws_messages = 0;  // messages received from them
  std::int64_t ws_dropped = 0;   // clients dropped for not reading
};

class Server {
 public:
  static core::Result<std::unique_ptr<Server>> Start(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const { return port_; }
  // http://ADDRESS:PORT/
  std::string url() const;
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
};

// The target of a request line is one of the server's: "/" (or "/index.html"), "/api/run", "/ws",
// with any query string ignored; "" otherwise.
std::string Route(std::string_view target);

}  // namespace fast::view
