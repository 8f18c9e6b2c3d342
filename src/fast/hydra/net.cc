#include "fast/hydra/net.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>

namespace fast::hydra {

void UniqueFd::Reset() {
  if (fd_ >= 0) {
    close(fd_);
  }
  fd_ = -1;
}

core::Result<HostPort> ParseHostPort(std::string_view s, std::uint16_t default_port) {
  HostPort hp;
  hp.port = default_port;
  const auto colon = s.rfind(':');
  std::string_view host = s;
  if (colon != std::string_view::npos) {
    host = s.substr(0, colon);
    const std::string_view p = s.substr(colon + 1);
    unsigned v = 0;
    auto [ptr, ec] = std::from_chars(p.data(), p.data() + p.size(), v);
    if (ec != std::errc() || ptr != p.data() + p.size() || v > 65535) {
      return core::Error{fmt::format("bad port '{}' in '{}'", p, s)};
    }
    hp.port = static_cast<std::uint16_t>(v);
  }
  hp.host = host.empty() || host == "localhost" ? "127.0.0.1" : std::string(host);
  in_addr a{};
  if (inet_pton(AF_INET, hp.host.c_str(), &a) != 1) {
    return core::Error{fmt::format("bad IPv4 address '{}' in '{}'", hp.host, s)};
  }
  return hp;
}

namespace {
sockaddr_in ToSockaddr(const HostPort& hp) {
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(hp.port);
  inet_pton(AF_INET, hp.host.c_str(), &sa.sin_addr);
  return sa;
}
}  // namespace

core::Result<UniqueFd> ListenTcp(const HostPort& where) {
  UniqueFd fd(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (fd.get() < 0) {
    return core::Error{fmt::format("socket: {}", std::strerror(errno))};
  }
  int one = 1;
  setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sa = ToSockaddr(where);
  if (bind(fd.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
    return core::Error{fmt::format("bind {}:{}: {}", where.host, where.port, std::strerror(errno))};
  }
  if (listen(fd.get(), 64) != 0) {
    return core::Error{fmt::format("listen: {}", std::strerror(errno))};
  }
  return fd;
}

std::uint16_t LocalPort(int fd) {
  sockaddr_in sa{};
  socklen_t n = sizeof sa;
  getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &n);
  return ntohs(sa.sin_port);
}

void SetNonBlocking(int fd) {
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
}

void SetNoDelay(int fd) {
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

core::Result<UniqueFd> ConnectTcp(const HostPort& where, std::int64_t timeout_ns) {
  const std::int64_t deadline = MonotonicNs() + timeout_ns;
  std::string last;
  // Retry refused connections until the deadline: the server may still be starting.
  while (MonotonicNs() < deadline) {
    UniqueFd fd(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (fd.get() < 0) {
      return core::Error{fmt::format("socket: {}", std::strerror(errno))};
    }
    sockaddr_in sa = ToSockaddr(where);
    if (connect(fd.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) == 0) {
      SetNoDelay(fd.get());
      return fd;
    }
    last = std::strerror(errno);
    usleep(20000);
  }
  return core::Error{
      fmt::format("connect {}:{}: {}", where.host, where.port, last.empty() ? "timed out" : last)};
}

core::Status WriteAll(int fd, std::span<const std::byte> bytes) {
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = send(fd, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      if (errno == EAGAIN || errno == EWOULDBLOCK) {
        pollfd p{fd, POLLOUT, 0};
        if (poll(&p, 1, 1000) <= 0) {
          return core::Error{"send: peer not reading for 1 s"};
        }
        continue;
      }
      return core::Error{fmt::format("send: {}", std::strerror(errno))};
    }
    off += static_cast<std::size_t>(n);
  }
  return {};
}

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t WallNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace fast::hydra
