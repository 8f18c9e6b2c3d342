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
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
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
  std::function<void(const std::string&)> log;   // one line per event (also kept, see Log())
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

class Server {
 public:
  static core::Result<std::unique_ptr<Server>> Start(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const { return port_; }
  // "host:port" clients connect to.
  std::string address() const;

  // Broadcasts run control to every client (as if requested by "server").
  void SetRunState(RunState s);
  RunState run_state() const;

  std::vector<std::string> Clients() const;  // names, sorted
  std::vector<LinkInfo> Links() const;       // by link id
  std::vector<std::string> Log() const;

  class Impl;

 private:
  Server() = default;
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
  std::string host_;
};

}  // namespace fast::hydra
