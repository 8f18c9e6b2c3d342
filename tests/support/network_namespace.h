// Test support (tests/support, never installed): isolates a test or benchmark process in a network
// namespace of its own (Cyclone DDS binds all addresses, DESIGN.md section 9), and makes several
// "hosts" of network namespaces joined by a bridge.
#pragma once

#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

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

namespace fast::testing {

// N "hosts" on this machine for the tests and benchmarks of several hosts: network namespaces
// h<id>-0 .. h<id>-(N-1), each with loopback up and one veth link (10.78.<id % 200>.<k + 1>/24)
// whose other end is in a bridge of a hub namespace, multicast routed over the link (Cyclone DDS
// discovers peers by multicast); the bridge's multicast snooping is off so every host sees every
// group without an IGMP querier. Needs root (ip netns add). Removed when the object goes.
class NamespaceHosts {
 public:
  explicit NamespaceHosts(int n) {
    const int id = static_cast<int>(::getpid() % 100000);
    subnet_ = "10.78." + std::to_string(id % 200) + ".";
    hub_ = "fph" + std::to_string(id);
    std::string script = "set -e\nip netns add " + hub_ + "\nip -n " + hub_ +
                         " link add br0 type bridge mcast_snooping 0\nip -n " + hub_ + " link set br0 up\n";
    for (int k = 0; k < n; ++k) {
      const std::string ns = "fp" + std::to_string(id) + "-" + std::to_string(k);
      const std::string v = "v" + std::to_string(k);
      names_.push_back(ns);
      script += "ip netns add " + ns + "\nip -n " + ns + " link set lo up\nip -n " + ns + " link add " + v +
                " type veth peer name " + v + "h netns " + hub_ + "\nip -n " + hub_ + " link set " + v +
                "h master br0 up\nip -n " + ns + " addr add " + address(k) + "/24 dev " + v + "\nip -n " +
                ns + " link set " + v + " up\nip -n " + ns + " route add 224.0.0.0/4 dev " + v + "\n";
    }
    script_ = "/tmp/fast_netns_" + std::to_string(id) + ".sh";
    if (FILE* f = std::fopen(script_.c_str(), "w")) {
      std::fputs(script.c_str(), f);
      std::fclose(f);
      ok_ = std::system(("bash " + script_ + " >" + script_ + ".log 2>&1").c_str()) == 0;
    }
  }
  ~NamespaceHosts() {
    for (const auto& n : names_) (void)std::system(("ip netns del " + n + " 2>/dev/null").c_str());
    (void)std::system(("ip netns del " + hub_ + " 2>/dev/null").c_str());
    std::remove(script_.c_str());
    std::remove((script_ + ".log").c_str());
  }
  NamespaceHosts(const NamespaceHosts&) = delete;
  NamespaceHosts& operator=(const NamespaceHosts&) = delete;

  bool ok() const { return ok_; }
  // The setup script's output (why it failed).
  std::string why() const {
    std::string s;
    if (FILE* f = std::fopen((script_ + ".log").c_str(), "r")) {
      char buf[512];
      while (std::size_t got = std::fread(buf, 1, sizeof buf, f)) s.append(buf, got);
      std::fclose(f);
    }
    return s;
  }
  // Host k's namespace and address.
  const std::string& name(int k) const { return names_[static_cast<std::size_t>(k)]; }
  std::string address(int k) const { return subnet_ + std::to_string(k + 1); }

 private:
  std::string subnet_, hub_, script_;
  std::vector<std::string> names_;
  bool ok_ = false;
};

}  // namespace fast::testing
