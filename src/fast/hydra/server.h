// The HYDRA server (`fast server`): registry of clients and their Services, matching of providers
// to consumers, the choice of transport, liveliness, PPS and run-control broadcast. It only sets
// links up and down; data flows point to point between the clients.
//
// Matching: one provider per Service key (name@spacecraft) and any number of consumers; the data
// type name and version must be equal or the match is refused with a message to both ends.
// Transport: the Service preference if given (provider's, else consumer's; a conflict is refused),
// otherwise inproc for one process, shm for one host, dds for different hosts. A client is lost
// when its connection closes (kill -9 included) or it is silent for longer than its lease; its
// peers are told by name and its consumers re-match when a provider of the Service returns.
//
// Careless or hostile clients (docs/reliability.md, "The HYDRA server"): what a connection may make
// the server hold is bounded (input buffer, output queue, services, connections, log lines) and a
// client over a bound is dropped and counted (ServerStats), never waited for; each declaration is
// matched in O(log n). Declaring Services and run control need the run token: a random secret made
// at start (or given), which clients present in their hello. A client without it may listen (PPS,
// run state) and nothing else.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/hydra/connector.h"
#include "fast/hydra/control.h"

namespace fast::hydra {

struct ServerOptions {
  std::string listen = "127.0.0.1:7400";       // loopback unless told an address
  std::int64_t pps_period_ns = 1'000'000'000;  // 0 turns the PPS off
  std::uint32_t dds_domain = 0;
  std::int64_t send_timeout_ns = 1'000'000'000;  // given to every link
  std::function<void(const std::string&)> log;   // one line per event (the recent ones kept, see Log())

  // The run token. Empty: a fresh random one (Server::token()).
  std::string token;
  // When set, the token is written there (mode 0600) at start and the file removed at stop.
  std::string token_file;
  // Also write it to RuntimeTokenPath(listen host, port), where this user's clients on this host
  // find it without being told (removed at stop).
  bool runtime_token_file = true;

  // Bounds. A client over one is dropped (or its request refused) with a message and counted.
  std::size_t max_clients = 256;                                       // connections, before and after hello
  std::size_t max_services_per_client = 1024;                          // declarations a client may hold
  std::size_t max_frame_bytes = kControlMaxPayload + kPacketOverhead;  // one control packet
  std::size_t max_input_buffer_bytes = 256 * 1024;  // read from a connection and not yet handled
  // Input budget: a client may send this many bytes at once, then this many per second (a token
  // bucket). A legitimate client sends a few kB per second (a declaration is about 100 bytes).
  std::size_t max_input_burst_bytes = 1024 * 1024;
  std::size_t max_input_bytes_per_s = 512 * 1024;
  std::size_t max_output_queue_bytes = 1024 * 1024;  // queued for a client that does not read
  std::size_t log_lines = 4096;                      // Log() keeps the most recent ones
  std::size_t refusals_logged_per_client = 8;        // then they are only counted
};

struct LinkInfo {
  std::uint64_t link_id = 0;
  std::string service;  // key, e.g. "imu@1"
  std::string provider;
  std::string consumer;
  Transport transport = Transport::kAuto;
  bool up = false;
  friend bool operator==(const LinkInfo&, const LinkInfo&) = default;
};

struct ServerStats {
  std::uint64_t dropped_flooding = 0;         // over the input budget
  std::uint64_t dropped_oversized = 0;        // a packet longer than max_frame_bytes
  std::uint64_t dropped_corrupt = 0;          // bytes that are not control packets
  std::uint64_t dropped_slow = 0;             // output queue over max_output_queue_bytes
  std::uint64_t refused_full = 0;             // connections over max_clients
  std::uint64_t refused_bad_token = 0;        // hellos with a wrong token
  std::uint64_t refused_unauthenticated = 0;  // declarations and run-control requests without it
  std::uint64_t refused_service_limit = 0;    // declarations over max_services_per_client
  std::uint64_t log_lines_dropped = 0;        // older lines no longer in Log()
  std::size_t input_high_water = 0;           // most bytes ever buffered for one connection
  std::size_t output_high_water = 0;          // most bytes ever queued for one connection
  std::size_t services = 0;
  std::size_t links = 0;
};

// The server's state and message handling without sockets, threads or clocks: bytes in and out per
// connection. Server runs one behind a poll loop; the fuzzer and tests drive one directly. Not
// thread-safe.
class ServerCore {
 public:
  explicit ServerCore(ServerOptions options);  // options.token must be set
  ~ServerCore();
  ServerCore(const ServerCore&) = delete;
  ServerCore& operator=(const ServerCore&) = delete;

  // A new connection. Over max_clients it is refused at once (Closing() hands its refusal out).
  std::uint32_t Open(std::int64_t now_ns);
  // How many bytes Receive takes now (0 for a connection that is gone or being dropped).
  std::size_t Room(std::uint32_t conn) const;
  // Bytes read from a connection (at most Room). Whole packets are handled at once.
  void Receive(std::uint32_t conn, std::span<const std::byte> bytes, std::int64_t now_ns);
  // The peer closed the connection (or it failed), after everything it sent was given to Receive.
  void Closed(std::uint32_t conn, const std::string& reason);
  // Leases, the PPS when due, and the dropping of dead clients.
  void Tick(std::int64_t now_ns);
  // When Tick next has work (the PPS), or INT64_MAX.
  std::int64_t NextDue() const;

  // Bytes queued for a live connection; Sent() removes the first n of them.
  std::span<const std::byte> Output(std::uint32_t conn) const;
  void Sent(std::uint32_t conn, std::size_t n);
  // Connections to close, each with what may still be sent to it first (a refusal), once; their
  // ids are gone from the core afterwards.
  struct Closing {
    std::uint32_t conn = 0;
    std::vector<std::byte> last_words;
  };
  std::vector<Closing> TakeClosing();
  std::vector<std::uint32_t> Connections() const;

  void SetRunState(RunState s, const std::string& by);
  RunState run_state() const;
  std::vector<std::string> Clients() const;  // names, sorted
  std::vector<LinkInfo> Links() const;       // by link id
  std::vector<std::string> Log() const;      // the most recent log_lines lines
  void Log(std::string line);
  ServerStats stats() const;
  const ServerOptions& options() const;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The token of a Server running in this process that listens on host:port, or empty. A client in
// the same process as its server takes it from here (it could read the server's memory anyway).
std::string InProcessToken(const std::string& host, std::uint16_t port);

class Server {
 public:
  static core::Result<std::unique_ptr<Server>> Start(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const { return port_; }
  // "host:port" clients connect to.
  std::string address() const;
  // The run token clients must present to declare Services or request run control.
  const std::string& token() const { return token_; }
  // Where the token was written for this user's clients on this host (empty if nowhere).
  const std::string& runtime_token_path() const { return runtime_token_path_; }

  // Broadcasts run control to every client (as if requested by "server").
  void SetRunState(RunState s);
  RunState run_state() const;

  std::vector<std::string> Clients() const;  // names, sorted
  std::vector<LinkInfo> Links() const;       // by link id
  std::vector<std::string> Log() const;      // the most recent lines (ServerOptions::log_lines)
  ServerStats stats() const;

  class Impl;

 private:
  Server() = default;
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
  std::string host_;
  std::string token_;
  std::string runtime_token_path_;
};

}  // namespace fast::hydra
