// Ready-made programs over the library, shared by the `fast server` / `fast hydra-demo` commands
// and the multi-process integration tests. Each prints one line per event to `out`:
//   ready
//   event <mono_ns> <appeared|lost|refused|gone> <service> <peer> <transport> <source> <message...>
//   data <mono_ns> <sequence> <k> <spacecraft> <valid 0|1>
//   run <mono_ns> <running|paused|stopped> <requested by>
//   pps <mono_ns> <count>
//   writer-lost <mono_ns>
#pragma once

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <string>

#include "fast/hydra/client.h"
#include "fast/hydra/server.h"

namespace fast::hydra {

// The demo Service payload: a counter and a value derived from it, so receivers can check content.
struct DemoSample {
  static constexpr std::uint32_t kTypeId = 2001;
  static constexpr const char* kTypeName = "DemoSample";
  static constexpr std::uint32_t kTypeVersion = 1;
  std::int32_t spacecraft = 0;
  std::uint64_t k = 0;
  std::int64_t sent_mono_ns = 0;
  std::array<double, 3> value{};  // (k, -k, spacecraft)
  template <typename V>
  void Fields(V& v) {
    v(spacecraft, k, sent_mono_ns, value);
  }
};

struct DemoOptions {
  std::string server = "127.0.0.1:7400";
  std::string name;
  std::string service = "demo";
  std::int32_t spacecraft = 1;
  double rate_hz = 100;
  std::uint64_t count = 0;  // 0 = until stopped
  Transport transport = Transport::kAuto;
  std::uint32_t type_version = 1;
  bool print_data = true;
  std::int64_t lease_ns = kDefaultLeaseNs;
};

// Each returns a process exit code; they stop when `stop` becomes true (or after `count`).
int RunServer(const ServerOptions& options, const std::atomic<bool>& stop, std::ostream& out);
int RunDemoProvider(const DemoOptions& options, const std::atomic<bool>& stop, std::ostream& out);
int RunDemoConsumer(const DemoOptions& options, const std::atomic<bool>& stop, std::ostream& out);
// Raw DDS connector ends (no server), for the liveliness test: the writer sends forever; the
// reader prints `data` lines and `writer-lost` once the lease expires.
int RunDdsWriter(const std::string& link, const std::atomic<bool>& stop, std::ostream& out);
int RunDdsReader(const std::string& link, const std::atomic<bool>& stop, std::ostream& out);

}  // namespace fast::hydra
