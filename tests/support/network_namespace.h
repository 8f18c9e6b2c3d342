// Test support (tests/support, never installed): isolates a test or benchmark process in a network
// namespace of its own (Cyclone DDS binds all addresses, DESIGN.md section 9).
#pragma once

#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>

namespace fast::hydra::testing {

// Moves the calling process (call before any thread or DDS entity exists) into a new network
// namespace with loopback up and multicast routed over it. Returns an empty string on success, or
// why it could not (for example not root).
inline std::string EnterPrivateNetworkNamespace() {
  if (unshare(CLONE_NEWNET) != 0) {
    return std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno);
  }
  if (std::system("ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo") !=
      0) {
    return "could not bring up loopback with multicast in the new namespace";
  }
  return {};
}

}  // namespace fast::hydra::testing
