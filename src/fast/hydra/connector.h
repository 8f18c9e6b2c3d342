// Connectors move bytes between the two ends of one link and nothing else (DESIGN.md section 1):
// `inproc` (same process), `shm` (same host, lock-free SPSC ring in shared memory) and `dds`
// (other hosts, Eclipse Cyclone DDS). Every connector delivers the same bytes in the same order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "fast/core/error.h"

namespace fast::hydra {

enum class Transport : std::uint8_t { kAuto = 0, kInproc, kShm, kDds };
enum class Delivery : std::uint8_t { kReliable = 0, kLatestValue };
// How a reader waits for data: spin on the ring (lowest latency, burns a core) or sleep in the kernel.
enum class WaitMode : std::uint8_t { kBlocking = 0, kBusyPoll };

std::string_view ToString(Transport t);
core::Result<Transport> ParseTransport(std::string_view s);
std::string_view ToString(Delivery d);

inline constexpr std::int64_t kDefaultLeaseNs = 200'000'000;  // 200 ms liveliness lease

// Everything both ends of a link must agree on. The server fills it in and sends it to both.
struct LinkSpec {
  std::string name;  // unique link name: shm object, inproc key or DDS topic
  Delivery delivery = Delivery::kReliable;
  std::uint32_t max_message_bytes = 4096;        // largest message (a whole encoded packet)
  std::uint32_t depth = 256;                     // ring slots or DDS history depth (reliable)
  std::int64_t lease_ns = kDefaultLeaseNs;       // DDS liveliness lease
  std::int64_t send_timeout_ns = 1'000'000'000;  // how long a reliable send waits for space
  std::uint32_t dds_domain = 0;

  template <typename V>
  void Fields(V& v) {
    v(name, delivery, max_message_bytes, depth, lease_ns, send_timeout_ns, dds_domain);
  }
};

class LinkWriter {
 public:
  virtual ~LinkWriter() = default;
  virtual Transport transport() const = 0;
  // Sends one message (1..max_message_bytes). Reliable links wait up to send_timeout_ns for space.
  virtual core::Status Send(std::span<const std::byte> message) = 0;
  // Waits until a reader is attached (DDS discovery is asynchronous; the rings attach synchronously).
  virtual core::Status WaitForReader(std::int64_t /*timeout_ns*/) { return {}; }
};

class LinkReader {
 public:
  virtual ~LinkReader() = default;
  virtual Transport transport() const = 0;
  // Copies the next message into `buf` (at least max_message_bytes) and returns its size, or 0
  // when there is none. Latest-value links return only the newest message.
  virtual core::Result<std::size_t> TryReceive(std::span<std::byte> buf) = 0;
  // As TryReceive but waits up to timeout_ns; 0 on timeout.
  virtual core::Result<std::size_t> Receive(std::span<std::byte> buf, std::int64_t timeout_ns) = 0;
  // False once the writer is known to be gone (closed, or its liveliness lease expired).
  virtual bool WriterAlive() = 0;
};

class Connector {
 public:
  virtual ~Connector() = default;
  virtual Transport transport() const = 0;
  virtual core::Result<std::unique_ptr<LinkWriter>> OpenWriter(const LinkSpec& spec) = 0;
  virtual core::Result<std::unique_ptr<LinkReader>> OpenReader(const LinkSpec& spec, WaitMode wait) = 0;
};

// The process-wide connector for a transport (kAuto is not a connector). DDS is created on first use.
core::Result<Connector*> GetConnector(Transport t);

}  // namespace fast::hydra
