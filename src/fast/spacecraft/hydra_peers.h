// The window exchange of a split formation over HYDRA (Formation::SetPeerLink; protocol at the top of
// formation.h). Library FAST::spacecraft_hydra, in the build tree only: HYDRA is not part of the
// installed package, so neither is this (the header names no HYDRA type).
//
// Process p of n is the HYDRA client "<run>-<p>". For every other process q it provides the Service
// "<run>.to<q>@<p>" (its packets to q) and consumes "<run>.to<p>@<q>" (q's packets to it), type
// LockstepWindow v1, reliable. The server matches each pair and picks the connector: inproc within
// one process, shm between processes on one host, dds between hosts. A window packet is one HYDRA
// Packet (header, CRC-32C) whose payload is the WindowPacket marshaled field by field (doubles as
// their bits). Loss comes from HYDRA liveliness: a closed control connection (kill -9), a lapsed
// lease, a closed ring or a lapsed DDS lease, each reported by the client with the peer's name.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/spacecraft/formation.h"

namespace fast::spacecraft {

struct HydraPeerOptions {
  std::string server = "127.0.0.1:7400";  // host:port of `fast server`
  std::string run = "lockstep";           // prefix of client and Service names; [A-Za-z0-9_.-]
  int process = 0;                        // this process, 0..processes-1
  int processes = 1;
  std::string transport = "auto";          // auto (the server picks), inproc, shm or dds
  bool busy_poll = false;                  // spin on the ring while waiting (needs a core per process)
  std::uint32_t max_payload = 256 * 1024;  // largest window packet payload, bytes
  std::uint32_t depth = 4;                 // packets in flight per link (at most 2 are needed)
  std::int64_t lease_ns = 200'000'000;     // HYDRA liveliness lease
  std::int64_t connect_timeout_ns = 30'000'000'000;  // for every peer to join
  std::string host_id;  // empty: this host; tests set it to emulate several hosts
};

// Connects to the server, declares the Services and waits until the links to and from every other
// process are up. The error names the processes that did not join.
core::Result<std::unique_ptr<WindowPeerLink>> ConnectHydraPeers(const HydraPeerOptions& options);

// The payload of a window packet (without the HYDRA header and CRC) and back: for tests and tools.
void EncodeWindowPayload(const WindowPacket& p, std::vector<std::byte>& out);
core::Status DecodeWindowPayload(std::span<const std::byte> payload, WindowPacket& p);
// The HYDRA data type id of window packets.
inline constexpr std::uint32_t kWindowPacketTypeId = 0x4C4B5701u;  // "LKW", 1

}  // namespace fast::spacecraft
