#include "fast/spacecraft/hydra_peers.h"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/marshal.h"

namespace fast::spacecraft {
namespace {

// ---- wire format of a WindowPacket (HYDRA marshaling: little-endian, field by field) ----

void Put(hydra::Encoder& e, const devices::RemoteNodeState& s) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e.Put(s.T_WN.R(r, c));
  for (int k = 0; k < 3; ++k) e.Put(s.T_WN.p[k]);
  for (int k = 0; k < 3; ++k) e.Put(s.v_W[k]);
}

void Get(hydra::Decoder& d, devices::RemoteNodeState& s) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d.Get(s.T_WN.R(r, c));
  for (int k = 0; k < 3; ++k) d.Get(s.T_WN.p[k]);
  for (int k = 0; k < 3; ++k) d.Get(s.v_W[k]);
}

// A count on the wire, checked against the bytes left (each element takes at least `min_bytes`).
bool Count(hydra::Decoder& d, std::size_t min_bytes, std::uint32_t* n) {
  *n = d.GetUnsigned<std::uint32_t>();
  return d.ok() && *n <= d.remaining() / min_bytes;
}

}  // namespace

void EncodeWindowPayload(const WindowPacket& p, std::vector<std::byte>& out) {
  out.clear();
  hydra::Encoder e(out);
  e.Put(p.window);
  e.Put(p.end.ns);
  e.Put(p.formation_size);
  e.Put(p.lookahead.ns);
  e.Put(p.long_window.ns);
  e.Put(p.local);
  e.Put(p.local_names);
  e.PutUnsigned(static_cast<std::uint32_t>(p.requests.size()));
  for (const NodeRequest& r : p.requests) {
    e.Put(r.spacecraft);
    e.Put(r.node);
  }
  e.PutUnsigned(static_cast<std::uint32_t>(p.messages.size()));
  for (const Message& m : p.messages) {
    e(m.from, m.to, m.seq, m.sent_true.ns, m.sent_sclk.ns, m.deliver_true.ns, m.size);
    e.PutBytes(std::as_bytes(std::span(m.data).first(m.size)));
  }
  e.PutUnsigned(static_cast<std::uint32_t>(p.nodes.size()));
  for (const NodeSnapshot& n : p.nodes) {
    e(n.spacecraft, n.node, n.time.ns);
    Put(e, n.state);
  }
}

core::Status DecodeWindowPayload(std::span<const std::byte> payload, WindowPacket& p) {
  p.Clear();
  hydra::Decoder d(payload);
  const auto bad_count = [&](const char* what) {
    return core::Error{fmt::format("window {}: the count of {} is more than the {} bytes left allow",
                                   p.window, what, d.remaining())};
  };
  std::uint32_t n = 0;
  d(p.window, p.end.ns, p.formation_size, p.lookahead.ns, p.long_window.ns, p.local, p.local_names);
  if (!Count(d, 8, &n)) return bad_count("node requests");
  p.requests.resize(n);
  for (NodeRequest& r : p.requests) d(r.spacecraft, r.node);
  if (!Count(d, 42, &n)) return bad_count("messages");
  p.messages.resize(n);
  for (Message& m : p.messages) {
    d(m.from, m.to, m.seq, m.sent_true.ns, m.sent_sclk.ns, m.deliver_true.ns, m.size);
    if (m.size > kMaxMessageBytes || m.size > d.remaining()) {
      return core::Error{fmt::format("window {}: a message of {} bytes (at most {}, and {} left)", p.window,
                                     m.size, kMaxMessageBytes, d.remaining())};
    }
    for (std::uint16_t k = 0; k < m.size; ++k) d.Get(m.data[k]);
  }
  if (!Count(d, 16 + 15 * 8, &n)) return bad_count("node states");
  p.nodes.resize(n);
  for (NodeSnapshot& s : p.nodes) {
    d(s.spacecraft, s.node, s.time.ns);
    Get(d, s.state);
  }
  if (!d.ok()) return core::Error{fmt::format("payload of {} bytes ends early", payload.size())};
  if (!d.Done()) return core::Error{fmt::format("payload has {} trailing bytes", d.remaining())};
  return {};
}

namespace {

// Waits on a link in slices this long, to notice a lost peer (HYDRA reports it on another thread).
constexpr std::int64_t kSliceNs = 5'000'000;

struct LostBook {
  std::mutex mu;
  std::map<std::string, std::string> why;  // client name -> how its loss was noticed
};

class HydraPeers final : public WindowPeerLink {
 public:
  struct Peer {
    int process = 0;
    std::string name;
    std::shared_ptr<hydra::Publisher> pub;
    std::shared_ptr<hydra::Subscription> sub;
    hydra::PacketCounters seen;
  };

  ~HydraPeers() override {
    peers_.clear();  // withdraw the Services first
    client_.reset();
  }

  int peers() const override { return static_cast<int>(peers_.size()); }
  std::string PeerName(int peer) const override { return peers_[static_cast<std::size_t>(peer)].name; }

  core::Status Send(int peer, const WindowPacket& p) override {
    Peer& q = peers_[static_cast<std::size_t>(peer)];
    EncodeWindowPayload(p, buf_);
    if (buf_.size() > o_.max_payload)
      return core::Error{fmt::format("the window packet is {} bytes, above max_payload {} (HydraPeerOptions)",
                                     buf_.size(), o_.max_payload)};
    return q.pub->Publish(buf_, hydra::PublishTags{0, p.end.ns});
  }

  Received Receive(int peer, WindowPacket& p, std::int64_t timeout_ns) override {
    Peer& q = peers_[static_cast<std::size_t>(peer)];
    const std::int64_t deadline = MonotonicNs() + timeout_ns;
    for (;;) {
      const std::int64_t left = std::max<std::int64_t>(0, deadline - MonotonicNs());
      auto m = q.sub->Wait(std::min<std::int64_t>(left, kSliceNs));
      // HYDRA skips (and counts) a packet it rejects; one rejected here is a window that never comes.
      const hydra::PacketCounters c = q.sub->counters();
      if (c.rejected_total() > q.seen.rejected_total()) {
        std::string why;
        for (std::size_t r = 0; r < hydra::kRejectReasonCount; ++r)
          if (const auto k = c.rejected[r] - q.seen.rejected[r]; k > 0)
            why += fmt::format("{}{} packet{} {}", why.empty() ? "" : ", ", k, k == 1 ? "" : "s",
                               hydra::ToString(static_cast<hydra::RejectReason>(r)));
        q.seen = c;
        return {Outcome::kRejected, "HYDRA rejected " + why};
      }
      q.seen = c;
      if (!m.ok()) return {Outcome::kLost, "link error: " + m.error().message};
      if (m->has_value()) {
        if (auto s = DecodeWindowPayload((*m)->payload, p); !s.ok())
          return {Outcome::kRejected, "does not decode: " + s.message()};
        return {Outcome::kPacket, {}};
      }
      {
        std::lock_guard lock(lost_->mu);
        if (auto it = lost_->why.find(q.name); it != lost_->why.end()) return {Outcome::kLost, it->second};
      }
      if (!q.sub->connected()) return {Outcome::kLost, "link closed"};
      if (MonotonicNs() >= deadline) return {Outcome::kTimeout, {}};
    }
  }

  std::string Describe() const override {
    std::string s = fmt::format("process {} of {} '{}' (server {}):", o_.process, o_.processes,
                                client_->name(), o_.server);
    for (const Peer& q : peers_)
      s += fmt::format(" '{}' over {}", q.name, hydra::ToString(q.sub->transport()));
    return s;
  }

  static core::Result<std::unique_ptr<WindowPeerLink>> Connect(const HydraPeerOptions& o) {
    if (o.processes < 1 || o.process < 0 || o.process >= o.processes)
      return core::Error{fmt::format("lockstep: process {} of {} is out of range", o.process, o.processes)};
    auto transport = hydra::ParseTransport(o.transport);
    if (!transport.ok()) return core::Error{"lockstep: " + transport.error().message};
    std::unique_ptr<HydraPeers> link(new HydraPeers());
    link->o_ = o;
    hydra::ClientOptions co;
    co.name = fmt::format("{}-{}", o.run, o.process);
    co.server = o.server;
    co.lease_ns = o.lease_ns;
    co.connect_timeout_ns = o.connect_timeout_ns;
    co.host_id = o.host_id;
    auto client = hydra::Client::Connect(co);
    if (!client.ok())
      return core::Error{
          fmt::format("lockstep: '{}' connecting to {}: {}", co.name, o.server, client.error().message)};
    link->client_ = std::move(client).value();
    auto lost = link->lost_;
    auto refused = std::make_shared<std::pair<std::mutex, std::string>>();
    link->client_->OnPeer([lost, refused](const hydra::PeerEvent& e) {
      if (e.kind == hydra::PeerEvent::Kind::kRefused) {
        std::lock_guard lock(refused->first);
        refused->second = e.message;
        return;
      }
      if (e.kind != hydra::PeerEvent::Kind::kLost && e.kind != hydra::PeerEvent::Kind::kClientGone) return;
      std::lock_guard lock(lost->mu);
      lost->why.emplace(e.peer, fmt::format("{} [{}]", e.message, e.source));
    });
    hydra::DataType type{"LockstepWindow", 1, kWindowPacketTypeId};
    for (int q = 0; q < o.processes; ++q) {
      if (q == o.process) continue;
      Peer peer;
      peer.process = q;
      peer.name = fmt::format("{}-{}", o.run, q);
      hydra::Service out;
      out.name = fmt::format("{}.to{}", o.run, q);
      out.spacecraft = o.process;
      out.type = type;
      out.delivery = hydra::Delivery::kReliable;
      out.transport = *transport;
      out.max_payload = o.max_payload;
      out.depth = o.depth;
      out.lease_ns = o.lease_ns;
      auto pub = link->client_->Provide(out);
      if (!pub.ok()) return core::Error{fmt::format("lockstep: '{}': {}", co.name, pub.error().message)};
      peer.pub = std::move(pub).value();
      hydra::Service in = out;
      in.name = fmt::format("{}.to{}", o.run, o.process);
      in.spacecraft = q;
      auto sub =
          link->client_->Consume(in, o.busy_poll ? hydra::WaitMode::kBusyPoll : hydra::WaitMode::kBlocking);
      if (!sub.ok()) return core::Error{fmt::format("lockstep: '{}': {}", co.name, sub.error().message)};
      peer.sub = std::move(sub).value();
      link->peers_.push_back(std::move(peer));
    }
    // Every link up in both directions: a packet published before its link is up would go nowhere.
    const std::int64_t deadline = MonotonicNs() + o.connect_timeout_ns;
    for (;;) {
      std::string missing;
      for (const Peer& q : link->peers_)
        if (q.pub->consumer_count() == 0 || !q.sub->connected())
          missing += fmt::format("{}'{}'", missing.empty() ? "" : ", ", q.name);
      if (missing.empty()) break;
      {
        std::lock_guard lock(refused->first);
        if (!refused->second.empty())
          return core::Error{fmt::format("lockstep: '{}': {}", co.name, refused->second)};
      }
      if (MonotonicNs() >= deadline)
        return core::Error{
            fmt::format("lockstep: '{}' (process {} of {}): {} did not join within {:.1f} s "
                        "(server {})",
                        co.name, o.process, o.processes, missing,
                        static_cast<double>(o.connect_timeout_ns) * 1e-9, o.server)};
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return std::unique_ptr<WindowPeerLink>(std::move(link));
  }

 private:
  HydraPeers() = default;
  HydraPeerOptions o_;
  std::unique_ptr<hydra::Client> client_;
  std::vector<Peer> peers_;
  std::shared_ptr<LostBook> lost_ = std::make_shared<LostBook>();
  std::vector<std::byte> buf_;
};

}  // namespace

core::Result<std::unique_ptr<WindowPeerLink>> ConnectHydraPeers(const HydraPeerOptions& options) {
  return HydraPeers::Connect(options);
}

}  // namespace fast::spacecraft
