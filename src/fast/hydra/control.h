// The control protocol between clients and the server: Packets over one TCP connection per client.
// The server is never on the data path; these messages only set links up and down, carry
// liveliness, the PPS and run control.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/hydra/connector.h"
#include "fast/hydra/packet.h"
#include "fast/hydra/service.h"

namespace fast::hydra {

inline constexpr std::uint16_t kControlProtocol = 2;  // 2: the hello carries the run token
inline constexpr std::uint32_t kControlMaxPayload = 64 * 1024;
inline constexpr std::uint16_t kDefaultServerPort = 7400;

enum class RunState : std::uint8_t { kStopped = 0, kRunning, kPaused };
std::string_view ToString(RunState s);
// "start" -> kRunning, "pause" -> kPaused, "stop" -> kStopped.
core::Result<RunState> ParseRunCommand(std::string_view s);

namespace msg {

// Type ids of control packets (the top range; data types use the rest).
enum : std::uint32_t {
  kHello = 0xF0000001u,
  kWelcome,
  kRefused,
  kDeclare,
  kDeclared,
  kWithdraw,
  kHeartbeat,
  kOpenWriter,
  kWriterReady,
  kOpenReader,
  kReaderReady,
  kLinkUp,
  kLinkDown,
  kMatchRefused,
  kClientGone,
  kPps,
  kRunControl,
  kRunControlRequest,
  kBye,
};

struct Hello {
  static constexpr std::uint32_t kTypeId = kHello;
  std::uint16_t protocol = kControlProtocol;
  std::string name;
  std::uint32_t pid = 0;
  std::string host_id;
  std::int64_t lease_ns = kDefaultLeaseNs;
  std::string token;  // the run token; empty: a listener (PPS, run state) that may not declare or control
  template <typename V>
  void Fields(V& v) {
    v(protocol, name, pid, host_id, lease_ns, token);
  }
};
struct Welcome {
  static constexpr std::uint32_t kTypeId = kWelcome;
  std::uint32_t client_id = 0;
  RunState run_state = RunState::kStopped;
  std::uint64_t pps_count = 0;
  template <typename V>
  void Fields(V& v) {
    v(client_id, run_state, pps_count);
  }
};
struct Refused {
  static constexpr std::uint32_t kTypeId = kRefused;
  std::string message;
  template <typename V>
  void Fields(V& v) {
    v(message);
  }
};
struct Declare {
  static constexpr std::uint32_t kTypeId = kDeclare;
  std::uint32_t request_id = 0;
  Service service;
  template <typename V>
  void Fields(V& v) {
    v(request_id, service);
  }
};
struct Declared {
  static constexpr std::uint32_t kTypeId = kDeclared;
  std::uint32_t request_id = 0;
  std::uint32_t service_id = 0;  // 0 when refused
  std::string message;           // why it was refused
  template <typename V>
  void Fields(V& v) {
    v(request_id, service_id, message);
  }
};
struct Withdraw {
  static constexpr std::uint32_t kTypeId = kWithdraw;
  std::uint32_t service_id = 0;
  template <typename V>
  void Fields(V& v) {
    v(service_id);
  }
};
struct Heartbeat {
  static constexpr std::uint32_t kTypeId = kHeartbeat;
  template <typename V>
  void Fields(V& /*v*/) {}
};
// Server -> provider: open the writer end. Server -> consumer: open the reader end.
struct OpenEnd {
  std::uint64_t link_id = 0;
  std::uint32_t service_id = 0;
  Transport transport = Transport::kShm;
  LinkSpec spec;
  std::string peer;  // the client at the other end
  template <typename V>
  void Fields(V& v) {
    v(link_id, service_id, transport, spec, peer);
  }
};
struct OpenWriter : OpenEnd {
  static constexpr std::uint32_t kTypeId = kOpenWriter;
};
struct OpenReader : OpenEnd {
  static constexpr std::uint32_t kTypeId = kOpenReader;
};
struct EndReady {
  std::uint64_t link_id = 0;
  std::string error;  // empty on success
  template <typename V>
  void Fields(V& v) {
    v(link_id, error);
  }
};
struct WriterReady : EndReady {
  static constexpr std::uint32_t kTypeId = kWriterReady;
};
struct ReaderReady : EndReady {
  static constexpr std::uint32_t kTypeId = kReaderReady;
};
struct LinkUp {
  static constexpr std::uint32_t kTypeId = kLinkUp;
  std::uint64_t link_id = 0;
  template <typename V>
  void Fields(V& v) {
    v(link_id);
  }
};
struct LinkDown {
  static constexpr std::uint32_t kTypeId = kLinkDown;
  std::uint64_t link_id = 0;
  std::string peer;
  std::string reason;
  template <typename V>
  void Fields(V& v) {
    v(link_id, peer, reason);
  }
};
struct MatchRefused {
  static constexpr std::uint32_t kTypeId = kMatchRefused;
  std::uint32_t service_id = 0;
  std::string peer;
  std::string message;
  template <typename V>
  void Fields(V& v) {
    v(service_id, peer, message);
  }
};
struct ClientGone {
  static constexpr std::uint32_t kTypeId = kClientGone;
  std::string name;
  std::string reason;
  template <typename V>
  void Fields(V& v) {
    v(name, reason);
  }
};
struct Pps {
  static constexpr std::uint32_t kTypeId = kPps;
  std::uint64_t count = 0;
  std::int64_t server_wall_ns = 0;  // CLOCK_REALTIME at the server when sent
  template <typename V>
  void Fields(V& v) {
    v(count, server_wall_ns);
  }
};
struct RunControl {
  static constexpr std::uint32_t kTypeId = kRunControl;
  RunState state = RunState::kStopped;
  std::uint64_t sequence = 0;
  std::string requested_by;
  template <typename V>
  void Fields(V& v) {
    v(state, sequence, requested_by);
  }
};
struct RunControlRequest {
  static constexpr std::uint32_t kTypeId = kRunControlRequest;
  RunState state = RunState::kStopped;
  template <typename V>
  void Fields(V& v) {
    v(state);
  }
};
struct Bye {
  static constexpr std::uint32_t kTypeId = kBye;
  template <typename V>
  void Fields(V& /*v*/) {}
};

}  // namespace msg

// Encodes a control message as one packet.
template <typename T>
std::vector<std::byte> EncodeControl(const T& m, std::uint64_t sequence) {
  std::vector<std::byte> out;
  PacketHeader h;
  h.sequence = sequence;
  FAST_CHECK(EncodeTyped(m, h, out).ok(), "control message too large");
  return out;
}

// Splits a TCP byte stream into packets. A stream that fails to decode is corrupt for good (there is
// no way to resynchronise), so the owner drops the connection; the reason is kept for the log.
class FrameAssembler {
 public:
  // Appends received bytes.
  void Append(std::span<const std::byte> bytes) { buf_.insert(buf_.end(), bytes.begin(), bytes.end()); }
  // The next complete packet, std::nullopt when more bytes are needed, or an error when corrupt.
  core::Result<std::optional<PacketView>> Next();
  const PacketCounters& counters() const { return decoder_.counters(); }

 private:
  std::vector<std::byte> buf_;
  std::vector<std::byte> current_;
  std::size_t consumed_ = 0;
  PacketDecoder decoder_{DecodeOptions{kControlMaxPayload, std::nullopt}};
};

// The run token (see server.h): a client takes it from ClientOptions::token, else from these
// environment variables (the token itself, or a file holding it), else from the owner-only file a
// server on this host writes for its address (RuntimeTokenPath).
inline constexpr const char* kTokenEnv = "FAST_HYDRA_TOKEN";
inline constexpr const char* kTokenFileEnv = "FAST_HYDRA_TOKEN_FILE";
inline constexpr std::size_t kTokenChars = 64;  // 32 random bytes in hex

// 32 bytes from getrandom (or /dev/urandom), as 64 lower-case hex digits.
core::Result<std::string> NewToken();
// Writes `token` and a newline to `path`, created or truncated with mode 0600 (never through a
// symbolic link; a file of another user is refused).
core::Status WriteTokenFile(const std::string& path, const std::string& token);
// The token in `path`: its first line, which must be 1..256 printable characters. A file that
// others may read or write, or that another user owns, is refused (it may not be the run's).
core::Result<std::string> ReadTokenFile(const std::string& path);
// Where a server listening on host:port keeps its token for the clients of this user on this host:
// $XDG_RUNTIME_DIR/fast-hydra, else /tmp/fast-hydra-UID (a 0700 directory created if missing;
// empty when it cannot be made or is not this user's alone), file "HOST-PORT.token".
std::string RuntimeTokenPath(const std::string& host, std::uint16_t port, bool create_dir);

// The identity of this host as the server compares it: boot id plus network namespace, so two
// network namespaces are two hosts (they cannot share loopback).
std::string HostIdentity();

}  // namespace fast::hydra
