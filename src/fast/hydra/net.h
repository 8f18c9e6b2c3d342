// Minimal TCP helpers for the control connection (IPv4; loopback unless told an address).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "fast/core/error.h"

namespace fast::hydra {

// An owned file descriptor.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { Reset(); }
  UniqueFd(UniqueFd&& o) noexcept : fd_(o.Release()) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept {
    if (this != &o) {
      Reset();
      fd_ = o.Release();
    }
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  int get() const { return fd_; }
  int Release() {
    const int f = fd_;
    fd_ = -1;
    return f;
  }
  void Reset();

 private:
  int fd_ = -1;
};

struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};
// "127.0.0.1:7400", "10.0.0.1" (default port) or ":7400" (loopback).
core::Result<HostPort> ParseHostPort(std::string_view s, std::uint16_t default_port);

// A listening socket bound to `where` (port 0 picks a free port).
core::Result<UniqueFd> ListenTcp(const HostPort& where);
std::uint16_t LocalPort(int fd);
// A connected socket, TCP_NODELAY set.
core::Result<UniqueFd> ConnectTcp(const HostPort& where, std::int64_t timeout_ns);
// Writes all bytes (blocking socket; retries on EINTR). Fails if the peer is gone.
core::Status WriteAll(int fd, std::span<const std::byte> bytes);
void SetNonBlocking(int fd);
void SetNoDelay(int fd);

std::int64_t MonotonicNs();
std::int64_t WallNs();

}  // namespace fast::hydra
