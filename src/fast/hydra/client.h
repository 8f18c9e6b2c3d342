// The HYDRA client library: declare the Services a process provides and consumes, publish,
// subscribe by callback or by polling, and learn when peers appear or go away. One TCP connection
// to the server carries control only; data goes over the connector the server picked.
//
// Threads: a control thread per Client (heartbeats, link set-up, events; callbacks given to OnPeer,
// OnRunControl and OnPps run on it, so keep them short) and one thread per callback Subscription.
// Publish and Poll/Wait may be called from any one thread per Publisher/Subscription.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/hydra/connector.h"
#include "fast/hydra/control.h"
#include "fast/hydra/packet.h"
#include "fast/hydra/service.h"

namespace fast::hydra {

struct ClientOptions {
  std::string name;                         // unique among connected clients
  std::string server = "127.0.0.1:7400";    // host:port of `fast server`
  std::int64_t lease_ns = kDefaultLeaseNs;  // the server drops us after this much silence
  std::int64_t connect_timeout_ns = 5'000'000'000;
  std::string host_id;  // empty: HostIdentity(); tests may set it to emulate other hosts
  // The run token (server.h). Empty: that of a Server in this process on the address, else
  // $FAST_HYDRA_TOKEN, else the file $FAST_HYDRA_TOKEN_FILE names, else the file a server on this
  // host wrote for the address (RuntimeTokenPath), else none: the client may then listen (PPS, run
  // state) but its declarations and run control are refused.
  std::string token;
  bool look_for_token = true;  // false: present `token` only (a client meant to be a listener)
};

struct PeerEvent {
  // kRefused: a match was refused, or (service empty) a request such as run control was.
  enum class Kind : std::uint8_t { kAppeared, kLost, kRefused, kClientGone };
  Kind kind = Kind::kAppeared;
  std::string service;  // key, e.g. "imu@1" (empty for kClientGone)
  std::string peer;     // the other client's name
  Transport transport = Transport::kAuto;
  std::string message;       // why (lost, refused)
  std::string source;        // "server" or "transport" (a DDS lease or a closed ring noticed it first)
  std::int64_t mono_ns = 0;  // CLOCK_MONOTONIC when this process learned it
};
std::string Describe(const PeerEvent& e);

struct Message {
  PacketHeader header;
  std::vector<std::byte> payload;
  std::int64_t received_mono_ns = 0;
};

struct PublishTags {
  std::int64_t sclk_ns = 0;
  std::int64_t true_time_ns = 0;
};

class Client;
class ClientImpl;

class Publisher {
 public:
  // Sends one packet (next sequence number) to every connected consumer. An error names the
  // consumer it failed for; the others still get it.
  core::Status Publish(std::span<const std::byte> payload, PublishTags tags = {});
  // Marshals `value` (see marshal.h) and publishes it; reuses a per-thread buffer, so no allocation
  // once warm.
  template <typename T>
  core::Status PublishValue(const T& value, PublishTags tags = {}) {
    thread_local std::vector<std::byte> payload;
    payload.clear();
    Encoder enc(payload);
    enc.Put(value);
    return Publish(payload, tags);
  }
  // Consumers the next Publish reaches (link up and, for DDS, the reader discovered).
  std::size_t consumer_count() const;
  const Service& service() const { return service_; }
  std::uint64_t published() const;

  struct State;
  explicit Publisher(Service s);
  ~Publisher();
  std::shared_ptr<State> state_;

 private:
  Service service_;
};

class Subscription {
 public:
  using Callback = std::function<void(const Message&)>;
  // The next valid packet, or nullopt. Corrupt packets are counted (counters()) and skipped.
  core::Result<std::optional<Message>> Poll();
  core::Result<std::optional<Message>> Wait(std::int64_t timeout_ns);
  // Allocation-free polling for step loops: copies the next valid packet's payload into `payload`
  // and its header into `header`; returns the payload size, or nullopt when there is none. A payload
  // larger than `payload` is an error (size the buffer to the Service's max_payload).
  core::Result<std::optional<std::size_t>> PollInto(PacketHeader& header, std::span<std::byte> payload);
  bool connected() const;
  std::string provider() const;
  Transport transport() const;
  PacketCounters counters() const;
  const Service& service() const { return service_; }

  struct State;
  explicit Subscription(Service s);
  ~Subscription();
  std::shared_ptr<State> state_;

 private:
  Service service_;
};

class Client {
 public:
  static core::Result<std::unique_ptr<Client>> Connect(ClientOptions options);
  ~Client();  // says goodbye, closes every link
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Declares a provided Service (role is set to provider). Fails with the server's message.
  core::Result<std::shared_ptr<Publisher>> Provide(Service s);
  // Declares a consumed Service. With a callback, a thread delivers each message to it.
  core::Result<std::shared_ptr<Subscription>> Consume(Service s, WaitMode wait = WaitMode::kBlocking,
                                                      Subscription::Callback callback = {});

  void OnPeer(std::function<void(const PeerEvent&)> f);
  void OnRunControl(std::function<void(RunState, const std::string& by)> f);
  void OnPps(std::function<void(std::uint64_t count, std::int64_t server_wall_ns)> f);
  core::Status RequestRunControl(RunState s);

  RunState run_state() const;
  std::uint64_t pps_count() const;
  std::vector<PeerEvent> Events() const;  // the most recent kEventsKept events
  static constexpr std::size_t kEventsKept = 4096;
  std::uint64_t events_dropped() const;  // older events no longer in Events()
  bool connected() const;                // false once the server connection is gone
  const std::string& name() const;

 private:
  Client() = default;
  std::shared_ptr<ClientImpl> impl_;
};

}  // namespace fast::hydra
