#include "fast/hydra/client.h"

#include <fmt/format.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "fast/hydra/net.h"
#include "fast/hydra/server.h"

namespace fast::hydra {

std::string Describe(const PeerEvent& e) {
  switch (e.kind) {
    case PeerEvent::Kind::kAppeared:
      return fmt::format("appeared {}: '{}' over {}", e.service, e.peer, ToString(e.transport));
    case PeerEvent::Kind::kLost:
      return fmt::format("lost {}: '{}' ({}) [{}]", e.service, e.peer, e.message, e.source);
    case PeerEvent::Kind::kRefused:
      return e.service.empty() ? fmt::format("refused: {}", e.message)
                               : fmt::format("refused {}: {}", e.service, e.message);
    case PeerEvent::Kind::kClientGone:
      return fmt::format("client '{}' gone: {}", e.peer, e.message);
  }
  return "?";
}

struct Publisher::State {
  struct Out {
    std::uint64_t link_id = 0;
    std::string peer;
    std::unique_ptr<LinkWriter> writer;
    bool up = false;       // the server said the reader end is open
    bool matched = false;  // the connector has a reader (DDS discovery done)
  };
  mutable std::mutex mu;
  std::vector<Out> outs;
  std::vector<std::byte> buf;
  std::uint64_t seq = 0;
  std::uint32_t service_id = 0;
  Service service;
  std::weak_ptr<ClientImpl> owner;
};

struct Subscription::State {
  mutable std::mutex mu;
  std::condition_variable cv;
  std::shared_ptr<LinkReader> reader;
  std::uint64_t link_id = 0;
  std::string provider;
  Transport transport = Transport::kAuto;
  bool lost_reported = false;
  bool closed = false;
  std::uint32_t service_id = 0;
  Service service;
  WaitMode wait = WaitMode::kBlocking;
  std::weak_ptr<ClientImpl> owner;
  // Used only by the receiving thread.
  PacketDecoder decoder;
  std::vector<std::byte> buf;
  std::int64_t next_alive_check = 0;
  // Snapshot of decoder counters for other threads.
  mutable std::mutex stats_mu;
  PacketCounters stats;
  // Callback delivery.
  std::thread thread;
  std::atomic<bool> stop{false};
};

class ClientImpl : public std::enable_shared_from_this<ClientImpl> {
 public:
  ClientOptions opts;
  UniqueFd fd;
  UniqueFd wake;
  std::thread control;
  std::atomic<bool> stop{false};
  std::atomic<bool> connected{true};
  std::mutex write_mu;
  std::uint64_t out_seq = 0;

  mutable std::mutex mu;
  std::condition_variable cv;
  std::map<std::uint32_t, std::shared_ptr<Publisher::State>> pubs;
  std::map<std::uint32_t, std::shared_ptr<Subscription::State>> subs;
  std::map<std::uint64_t, std::uint32_t> link_sid;
  struct Pending {
    Service service;
    WaitMode wait = WaitMode::kBlocking;
    std::optional<msg::Declared> reply;
    std::shared_ptr<Publisher::State> pub;
    std::shared_ptr<Subscription::State> sub;
  };
  std::map<std::uint32_t, Pending> pending;
  std::uint32_t next_request = 1;
  std::deque<PeerEvent> events;  // the most recent Client::kEventsKept
  std::uint64_t events_dropped = 0;
  std::function<void(const PeerEvent&)> on_peer;
  std::function<void(RunState, const std::string&)> on_run;
  std::function<void(std::uint64_t, std::int64_t)> on_pps;
  RunState run_state = RunState::kStopped;
  std::uint64_t pps_count = 0;
  FrameAssembler frames;

  template <typename T>
  core::Status Send(const T& m) {
    std::lock_guard lock(write_mu);
    auto bytes = EncodeControl(m, ++out_seq);
    return WriteAll(fd.get(), bytes);
  }

  void Emit(PeerEvent e) {
    e.mono_ns = MonotonicNs();
    std::function<void(const PeerEvent&)> f;
    {
      std::lock_guard lock(mu);
      events.push_back(e);
      if (events.size() > Client::kEventsKept) {
        events.pop_front();
        ++events_dropped;
      }
      f = on_peer;
    }
    if (f) {
      f(e);
    }
  }

  void ControlLoop() {
    const std::int64_t period = std::max<std::int64_t>(opts.lease_ns / 4, 5'000'000);
    std::int64_t next_hb = MonotonicNs() + period;
    std::vector<std::byte> buf(std::size_t{64} * 1024);
    while (!stop.load()) {
      const std::int64_t now = MonotonicNs();
      if (now >= next_hb) {
        if (!Send(msg::Heartbeat{}).ok()) {
          break;
        }
        next_hb = now + period;
      }
      pollfd p[2] = {{fd.get(), POLLIN, 0}, {wake.get(), POLLIN, 0}};
      const int timeout = static_cast<int>(std::max<std::int64_t>((next_hb - MonotonicNs()) / 1'000'000, 0));
      if (poll(p, 2, timeout) <= 0) {
        continue;
      }
      if (p[1].revents & POLLIN) {
        std::uint64_t v;
        (void)!read(wake.get(), &v, sizeof v);
      }
      if (!(p[0].revents & (POLLIN | POLLHUP | POLLERR))) {
        continue;
      }
      // One read per wake-up, handled before the next: what a server that never stops sending can
      // make this client hold is one read and one partial packet, and heartbeats still go out.
      bool gone = false;
      const ssize_t n = recv(fd.get(), buf.data(), buf.size(), MSG_DONTWAIT);
      if (n > 0) {
        frames.Append(std::span(buf).first(static_cast<std::size_t>(n)));
      } else if (n == 0 || (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK)) {
        gone = true;
      }
      for (;;) {
        auto next = frames.Next();
        if (!next.ok()) {
          gone = true;
          break;
        }
        if (!next->has_value()) {
          break;
        }
        Handle(**next);
      }
      if (gone) {
        break;
      }
    }
    if (!stop.load()) {
      connected = false;
      PeerEvent e;
      e.kind = PeerEvent::Kind::kClientGone;
      e.peer = "server";
      e.message = "connection to the server closed";
      e.source = "server";
      Emit(e);
      cv.notify_all();
    }
  }

  template <typename T>
  bool Parse(const PacketView& p, T& m) {
    return DecodeTyped(p, m).ok();
  }

  void Handle(const PacketView& p) {
    switch (p.header.type_id) {
      case msg::kDeclared: {
        msg::Declared d;
        if (!Parse(p, d)) {
          return;
        }
        std::lock_guard lock(mu);
        auto it = pending.find(d.request_id);
        if (it == pending.end()) {
          return;
        }
        Pending& pe = it->second;
        if (d.service_id != 0) {
          // Register before the next message: the server may open a link right after this reply.
          if (pe.service.role == Role::kProvider) {
            auto st = std::make_shared<Publisher::State>();
            st->service_id = d.service_id;
            st->service = pe.service;
            st->owner = weak_from_this();
            pubs[d.service_id] = st;
            pe.pub = st;
          } else {
            auto st = std::make_shared<Subscription::State>();
            st->service_id = d.service_id;
            st->service = pe.service;
            st->wait = pe.wait;
            st->owner = weak_from_this();
            st->decoder = PacketDecoder(DecodeOptions{pe.service.max_payload, pe.service.type.type_id});
            st->buf.resize(pe.service.max_payload + kPacketOverhead + 64);
            subs[d.service_id] = st;
            pe.sub = st;
          }
        }
        pe.reply = d;
        cv.notify_all();
        return;
      }
      case msg::kOpenWriter: {
        msg::OpenWriter o;
        if (!Parse(p, o)) {
          return;
        }
        msg::WriterReady r;
        r.link_id = o.link_id;
        std::shared_ptr<Publisher::State> st;
        {
          std::lock_guard lock(mu);
          auto it = pubs.find(o.service_id);
          if (it != pubs.end()) {
            st = it->second;
          }
          if (st) {
            link_sid[o.link_id] = o.service_id;
          }
        }
        if (!st) {
          r.error = "service withdrawn";
        } else {
          auto c = GetConnector(o.transport);
          auto w =
              c.ok() ? c.value()->OpenWriter(o.spec) : core::Result<std::unique_ptr<LinkWriter>>(c.error());
          if (!w.ok()) {
            r.error = w.error().message;
          } else {
            std::lock_guard lock(st->mu);
            Publisher::State::Out out;
            out.link_id = o.link_id;
            out.peer = o.peer;
            out.writer = std::move(w).value();
            st->outs.push_back(std::move(out));
          }
        }
        (void)Send(r);
        return;
      }
      case msg::kLinkUp: {
        msg::LinkUp u;
        if (!Parse(p, u)) {
          return;
        }
        auto st = PubOfLink(u.link_id);
        if (!st) {
          return;
        }
        PeerEvent e;
        {
          std::lock_guard lock(st->mu);
          for (auto& o : st->outs) {
            if (o.link_id != u.link_id) {
              continue;
            }
            o.up = true;
            e.peer = o.peer;
            e.transport = o.writer->transport();
          }
        }
        e.kind = PeerEvent::Kind::kAppeared;
        e.service = st->service.key();
        e.source = "server";
        Emit(e);
        return;
      }
      case msg::kOpenReader: {
        msg::OpenReader o;
        if (!Parse(p, o)) {
          return;
        }
        msg::ReaderReady r;
        r.link_id = o.link_id;
        std::shared_ptr<Subscription::State> st;
        {
          std::lock_guard lock(mu);
          auto it = subs.find(o.service_id);
          if (it != subs.end()) {
            st = it->second;
          }
          if (st) {
            link_sid[o.link_id] = o.service_id;
          }
        }
        if (!st) {
          r.error = "service withdrawn";
        } else {
          auto c = GetConnector(o.transport);
          auto rd = c.ok() ? c.value()->OpenReader(o.spec, st->wait)
                           : core::Result<std::unique_ptr<LinkReader>>(c.error());
          if (!rd.ok()) {
            r.error = rd.error().message;
          } else {
            std::lock_guard lock(st->mu);
            st->reader = std::shared_ptr<LinkReader>(std::move(rd).value());
            st->link_id = o.link_id;
            st->provider = o.peer;
            st->transport = o.transport;
            st->lost_reported = false;
            st->cv.notify_all();
          }
        }
        (void)Send(r);
        if (st && r.error.empty()) {
          PeerEvent e;
          e.kind = PeerEvent::Kind::kAppeared;
          e.service = st->service.key();
          e.peer = o.peer;
          e.transport = o.transport;
          e.source = "server";
          Emit(e);
        }
        return;
      }
      case msg::kLinkDown: {
        msg::LinkDown d;
        if (!Parse(p, d)) {
          return;
        }
        std::string service;
        Transport transport = Transport::kAuto;
        if (auto st = PubOfLink(d.link_id)) {
          std::lock_guard lock(st->mu);
          for (auto& o : st->outs) {
            if (o.link_id == d.link_id) {
              transport = o.writer->transport();
            }
          }
          std::erase_if(st->outs, [&](auto& o) { return o.link_id == d.link_id; });
          service = st->service.key();
        }
        if (auto st = SubOfLink(d.link_id)) {
          std::lock_guard lock(st->mu);
          if (st->link_id == d.link_id) {
            st->reader.reset();
            transport = st->transport;
          }
          service = st->service.key();
        }
        {
          std::lock_guard lock(mu);
          link_sid.erase(d.link_id);
        }
        PeerEvent e;
        e.kind = PeerEvent::Kind::kLost;
        e.service = service;
        e.transport = transport;
        e.peer = d.peer;
        e.message = d.reason;
        e.source = "server";
        Emit(e);
        return;
      }
      case msg::kMatchRefused: {
        msg::MatchRefused m;
        if (!Parse(p, m)) {
          return;
        }
        PeerEvent e;
        e.kind = PeerEvent::Kind::kRefused;
        {
          std::lock_guard lock(mu);
          if (auto it = pubs.find(m.service_id); it != pubs.end()) {
            e.service = it->second->service.key();
          }
          if (auto it = subs.find(m.service_id); it != subs.end()) {
            e.service = it->second->service.key();
          }
        }
        e.peer = m.peer;
        e.message = m.message;
        e.source = "server";
        Emit(e);
        return;
      }
      case msg::kClientGone: {
        msg::ClientGone g;
        if (!Parse(p, g)) {
          return;
        }
        PeerEvent e;
        e.kind = PeerEvent::Kind::kClientGone;
        e.peer = g.name;
        e.message = g.reason;
        e.source = "server";
        Emit(e);
        return;
      }
      case msg::kRefused: {  // a request the server refused (run control without the run token)
        msg::Refused r;
        if (!Parse(p, r)) {
          return;
        }
        PeerEvent e;
        e.kind = PeerEvent::Kind::kRefused;
        e.peer = "server";
        e.message = r.message;
        e.source = "server";
        Emit(e);
        return;
      }
      case msg::kPps: {
        msg::Pps m;
        if (!Parse(p, m)) {
          return;
        }
        std::function<void(std::uint64_t, std::int64_t)> f;
        {
          std::lock_guard lock(mu);
          pps_count = m.count;
          f = on_pps;
        }
        if (f) {
          f(m.count, m.server_wall_ns);
        }
        return;
      }
      case msg::kRunControl: {
        msg::RunControl m;
        if (!Parse(p, m)) {
          return;
        }
        std::function<void(RunState, const std::string&)> f;
        {
          std::lock_guard lock(mu);
          run_state = m.state;
          f = on_run;
        }
        if (f) {
          f(m.state, m.requested_by);
        }
        return;
      }
      default:
        return;
    }
  }

  std::shared_ptr<Publisher::State> PubOfLink(std::uint64_t link) {
    std::lock_guard lock(mu);
    auto l = link_sid.find(link);
    if (l == link_sid.end()) {
      return nullptr;
    }
    auto it = pubs.find(l->second);
    return it == pubs.end() ? nullptr : it->second;
  }
  std::shared_ptr<Subscription::State> SubOfLink(std::uint64_t link) {
    std::lock_guard lock(mu);
    auto l = link_sid.find(link);
    if (l == link_sid.end()) {
      return nullptr;
    }
    auto it = subs.find(l->second);
    return it == subs.end() ? nullptr : it->second;
  }

  core::Result<std::uint32_t> Declare(const Service& s, WaitMode wait, Pending* out) {
    if (auto st = Validate(s); !st.ok()) {
      return st.error();
    }
    std::uint32_t req = 0;
    {
      std::lock_guard lock(mu);
      req = next_request++;
      pending[req] = Pending{s, wait, std::nullopt, nullptr, nullptr};
    }
    if (auto st = Send(msg::Declare{req, s}); !st.ok()) {
      std::lock_guard lock(mu);
      pending.erase(req);
      return core::Error{"server connection: " + st.message()};
    }
    std::unique_lock lock(mu);
    const bool got = cv.wait_for(lock, std::chrono::seconds(5),
                                 [&] { return pending[req].reply.has_value() || !connected.load(); });
    Pending pe = std::move(pending[req]);
    pending.erase(req);
    if (!got || !pe.reply) {
      return core::Error{"no answer from the server to the declaration of " + s.key()};
    }
    if (pe.reply->service_id == 0) {
      return core::Error{pe.reply->message};
    }
    const std::uint32_t sid = pe.reply->service_id;
    *out = std::move(pe);
    return sid;
  }

  void Withdraw(std::uint32_t sid) {
    {
      std::lock_guard lock(mu);
      pubs.erase(sid);
      subs.erase(sid);
    }
    if (connected.load()) {
      (void)Send(msg::Withdraw{sid});
    }
  }
};

// ---- Publisher ----

Publisher::Publisher(Service s) : service_(std::move(s)) {}

Publisher::~Publisher() {
  if (!state_) {
    return;
  }
  if (auto o = state_->owner.lock()) {
    o->Withdraw(state_->service_id);
  }
  std::lock_guard lock(state_->mu);
  state_->outs.clear();
}

core::Status Publisher::Publish(std::span<const std::byte> payload, PublishTags tags) {
  State& st = *state_;
  std::lock_guard lock(st.mu);
  if (payload.size() > st.service.max_payload) {
    return core::Error{fmt::format("{}: payload of {} bytes above max_payload {}", st.service.key(),
                                   payload.size(), st.service.max_payload)};
  }
  PacketHeader h;
  h.type_id = st.service.type.type_id;
  h.sequence = st.seq++;
  h.sclk_ns = tags.sclk_ns;
  h.true_time_ns = tags.true_time_ns;
  st.buf.resize(kPacketOverhead + payload.size());
  auto n = EncodePacketInto(h, payload, st.buf);
  if (!n.ok()) {
    return n.error();
  }
  core::Status result;
  for (auto& o : st.outs) {
    if (!o.up) {
      continue;
    }
    if (!o.matched) {
      if (!o.writer->WaitForReader(0).ok()) {
        continue;
      }
      o.matched = true;
    }
    if (auto s = o.writer->Send(std::span(st.buf).first(*n)); !s.ok() && result.ok()) {
      result = core::Error{fmt::format("{} to '{}': {}", st.service.key(), o.peer, s.message())};
    }
  }
  return result;
}

std::size_t Publisher::consumer_count() const {
  std::lock_guard lock(state_->mu);
  std::size_t n = 0;
  for (auto& o : state_->outs) {
    if (o.up && !o.matched && o.writer->WaitForReader(0).ok()) {
      o.matched = true;
    }
    n += o.up && o.matched ? 1 : 0;
  }
  return n;
}

std::uint64_t Publisher::published() const {
  std::lock_guard lock(state_->mu);
  return state_->seq;
}

// ---- Subscription ----

Subscription::Subscription(Service s) : service_(std::move(s)) {}

Subscription::~Subscription() {
  if (!state_) {
    return;
  }
  state_->stop = true;
  state_->cv.notify_all();
  if (state_->thread.joinable()) {
    state_->thread.join();
  }
  if (auto o = state_->owner.lock()) {
    o->Withdraw(state_->service_id);
  }
  std::lock_guard lock(state_->mu);
  state_->reader.reset();
}

namespace {

// Reports the writer gone once when the connector notices it before the server does.
void CheckAlive(Subscription::State& st, const std::shared_ptr<LinkReader>& r, std::uint64_t link) {
  const std::int64_t now = MonotonicNs();
  if (now < st.next_alive_check) {
    return;
  }
  st.next_alive_check = now + 2'000'000;
  if (r->WriterAlive()) {
    return;
  }
  PeerEvent e;
  {
    std::lock_guard lock(st.mu);
    if (st.link_id != link || st.lost_reported) {
      return;
    }
    st.lost_reported = true;
    st.reader.reset();
    e.peer = st.provider;
    e.transport = st.transport;
  }
  e.kind = PeerEvent::Kind::kLost;
  e.service = st.service.key();
  e.message = r->transport() == Transport::kDds ? "liveliness lease expired" : "writer closed";
  e.source = "transport";
  if (auto o = st.owner.lock()) {
    o->Emit(e);
  }
}

std::optional<Message> DecodeInto(Subscription::State& st, std::size_t n) {
  Decoded d = st.decoder.Decode(std::span(st.buf).first(n));
  {
    std::lock_guard lock(st.stats_mu);
    st.stats = st.decoder.counters();
  }
  if (!d.ok()) {
    return std::nullopt;
  }
  Message m;
  m.header = d.packet.header;
  m.payload.assign(d.packet.payload.begin(), d.packet.payload.end());
  m.received_mono_ns = MonotonicNs();
  return m;
}

}  // namespace

core::Result<std::optional<Message>> Subscription::Poll() {
  State& st = *state_;
  std::shared_ptr<LinkReader> r;
  std::uint64_t link = 0;
  {
    std::lock_guard lock(st.mu);
    r = st.reader;
    link = st.link_id;
  }
  if (!r) {
    return std::optional<Message>{};
  }
  for (;;) {
    auto n = r->TryReceive(st.buf);
    if (!n.ok()) {
      return n.error();
    }
    if (*n == 0) {
      CheckAlive(st, r, link);
      return std::optional<Message>{};
    }
    if (auto m = DecodeInto(st, *n)) {
      return m;
    }
  }
}

core::Result<std::optional<std::size_t>> Subscription::PollInto(PacketHeader& header,
                                                                std::span<std::byte> payload) {
  State& st = *state_;
  std::shared_ptr<LinkReader> r;
  std::uint64_t link = 0;
  {
    std::lock_guard lock(st.mu);
    r = st.reader;
    link = st.link_id;
  }
  if (!r) {
    return std::optional<std::size_t>{};
  }
  for (;;) {
    auto n = r->TryReceive(st.buf);
    if (!n.ok()) {
      return n.error();
    }
    if (*n == 0) {
      CheckAlive(st, r, link);
      return std::optional<std::size_t>{};
    }
    Decoded d = st.decoder.Decode(std::span(st.buf).first(*n));
    {
      std::lock_guard lock(st.stats_mu);
      st.stats = st.decoder.counters();
    }
    if (!d.ok()) {
      continue;
    }
    if (d.packet.payload.size() > payload.size()) {
      return core::Error{fmt::format("{}: payload of {} bytes does not fit the {} byte buffer",
                                     st.service.key(), d.packet.payload.size(), payload.size())};
    }
    header = d.packet.header;
    if (!d.packet.payload.empty()) {
      std::memcpy(payload.data(), d.packet.payload.data(), d.packet.payload.size());
    }
    return std::optional<std::size_t>{d.packet.payload.size()};
  }
}

core::Result<std::optional<Message>> Subscription::Wait(std::int64_t timeout_ns) {
  State& st = *state_;
  const std::int64_t deadline = MonotonicNs() + timeout_ns;
  for (;;) {
    std::shared_ptr<LinkReader> r;
    std::uint64_t link = 0;
    {
      std::unique_lock lock(st.mu);
      const std::int64_t left = deadline - MonotonicNs();
      if (!st.reader && left > 0) {
        st.cv.wait_for(lock, std::chrono::nanoseconds(left), [&] { return st.reader || st.stop.load(); });
      }
      r = st.reader;
      link = st.link_id;
    }
    const std::int64_t left = deadline - MonotonicNs();
    if (!r) {
      return std::optional<Message>{};
    }
    auto n = r->Receive(st.buf, std::clamp<std::int64_t>(left, 0, 20'000'000));
    if (!n.ok()) {
      return n.error();
    }
    if (*n > 0) {
      if (auto m = DecodeInto(st, *n)) {
        return m;
      }
      continue;
    }
    CheckAlive(st, r, link);
    if (MonotonicNs() >= deadline || st.stop.load()) {
      return std::optional<Message>{};
    }
  }
}

bool Subscription::connected() const {
  std::lock_guard lock(state_->mu);
  return state_->reader != nullptr;
}

std::string Subscription::provider() const {
  std::lock_guard lock(state_->mu);
  return state_->reader ? state_->provider : "";
}

Transport Subscription::transport() const {
  std::lock_guard lock(state_->mu);
  return state_->reader ? state_->transport : Transport::kAuto;
}

PacketCounters Subscription::counters() const {
  std::lock_guard lock(state_->stats_mu);
  return state_->stats;
}

// ---- Client ----

namespace {

// The token a client presents: the option, that of a server in this process on the address, the
// environment, or the file a server on this host wrote for the address it listens on (its own
// host, or 0.0.0.0).
std::string FindToken(const ClientOptions& o, const HostPort& where) {
  if (!o.token.empty() || !o.look_for_token) {
    return o.token;
  }
  for (const std::string& host : {where.host, std::string("0.0.0.0")}) {
    if (std::string t = InProcessToken(host, where.port); !t.empty()) {
      return t;
    }
  }
  if (const char* t = std::getenv(kTokenEnv); t != nullptr && *t != '\0') {
    return t;
  }
  if (const char* f = std::getenv(kTokenFileEnv); f != nullptr && *f != '\0') {
    auto t = ReadTokenFile(f);
    return t.ok() ? *t : "";
  }
  for (const std::string& host : {where.host, std::string("0.0.0.0")}) {
    const std::string path = RuntimeTokenPath(host, where.port, false);
    if (path.empty()) {
      continue;
    }
    if (auto t = ReadTokenFile(path); t.ok()) {
      return *t;
    }
  }
  return "";
}

}  // namespace

core::Result<std::unique_ptr<Client>> Client::Connect(ClientOptions options) {
  if (options.name.empty()) {
    return core::Error{"client name is empty"};
  }
  auto where = ParseHostPort(options.server, kDefaultServerPort);
  if (!where.ok()) {
    return where.error();
  }
  auto fd = ConnectTcp(*where, options.connect_timeout_ns);
  if (!fd.ok()) {
    return fd.error();
  }
  auto impl = std::make_shared<ClientImpl>();
  impl->opts = std::move(options);
  impl->fd = std::move(fd).value();
  impl->wake = UniqueFd(eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
  msg::Hello h;
  h.name = impl->opts.name;
  h.pid = static_cast<std::uint32_t>(getpid());
  h.host_id = impl->opts.host_id.empty() ? HostIdentity() : impl->opts.host_id;
  h.lease_ns = impl->opts.lease_ns;
  h.token = FindToken(impl->opts, *where);
  if (auto st = impl->Send(h); !st.ok()) {
    return core::Error{"hello: " + st.message()};
  }
  // The first answer is Welcome or Refused.
  const std::int64_t deadline = MonotonicNs() + impl->opts.connect_timeout_ns;
  std::vector<std::byte> buf(4096);
  for (;;) {
    auto next = impl->frames.Next();
    if (!next.ok()) {
      return core::Error{"server: " + next.error().message};
    }
    if (next->has_value()) {
      const PacketView& p = **next;
      if (p.header.type_id == msg::kRefused) {
        msg::Refused r;
        (void)DecodeTyped(p, r);
        return core::Error{"server refused: " + r.message};
      }
      msg::Welcome w;
      if (auto st = DecodeTyped(p, w); !st.ok()) {
        return core::Error{"server: " + st.message()};
      }
      impl->run_state = w.run_state;
      impl->pps_count = w.pps_count;
      break;
    }
    const std::int64_t left = deadline - MonotonicNs();
    pollfd pf{impl->fd.get(), POLLIN, 0};
    if (left <= 0 || poll(&pf, 1, static_cast<int>(left / 1'000'000) + 1) <= 0) {
      return core::Error{"no welcome from the server"};
    }
    const ssize_t n = recv(impl->fd.get(), buf.data(), buf.size(), 0);
    if (n <= 0) {
      return core::Error{"server closed the connection during hello"};
    }
    impl->frames.Append(std::span(buf).first(static_cast<std::size_t>(n)));
  }
  ClientImpl* raw = impl.get();
  impl->control = std::thread([raw] { raw->ControlLoop(); });
  std::unique_ptr<Client> c(new Client());
  c->impl_ = std::move(impl);
  return c;
}

Client::~Client() {
  if (!impl_) {
    return;
  }
  if (impl_->connected.load()) {
    (void)impl_->Send(msg::Bye{});
  }
  impl_->stop = true;
  std::uint64_t one = 1;
  (void)!write(impl_->wake.get(), &one, sizeof one);
  impl_->control.join();
  // Close every link; Publisher/Subscription handles the user still holds become inert.
  std::map<std::uint32_t, std::shared_ptr<Publisher::State>> pubs;
  std::map<std::uint32_t, std::shared_ptr<Subscription::State>> subs;
  {
    std::lock_guard lock(impl_->mu);
    pubs.swap(impl_->pubs);
    subs.swap(impl_->subs);
  }
  for (auto& [sid, p] : pubs) {
    std::lock_guard lock(p->mu);
    p->outs.clear();
  }
  for (auto& [sid, s] : subs) {
    s->stop = true;
    std::lock_guard lock(s->mu);
    s->reader.reset();
    s->cv.notify_all();
  }
}

core::Result<std::shared_ptr<Publisher>> Client::Provide(Service s) {
  s.role = Role::kProvider;
  ClientImpl::Pending pe;
  auto sid = impl_->Declare(s, WaitMode::kBlocking, &pe);
  if (!sid.ok()) {
    return sid.error();
  }
  auto p = std::make_shared<Publisher>(s);
  p->state_ = pe.pub;
  return p;
}

core::Result<std::shared_ptr<Subscription>> Client::Consume(Service s, WaitMode wait,
                                                            Subscription::Callback callback) {
  s.role = Role::kConsumer;
  ClientImpl::Pending pe;
  auto sid = impl_->Declare(s, wait, &pe);
  if (!sid.ok()) {
    return sid.error();
  }
  auto sub = std::make_shared<Subscription>(s);
  sub->state_ = pe.sub;
  if (callback) {
    Subscription* raw = sub.get();
    sub->state_->thread = std::thread([raw, cb = std::move(callback)] {
      while (!raw->state_->stop.load()) {
        auto m = raw->Wait(50'000'000);
        if (m.ok() && m->has_value()) {
          cb(**m);
        }
      }
    });
  }
  return sub;
}

void Client::OnPeer(std::function<void(const PeerEvent&)> f) {
  std::lock_guard lock(impl_->mu);
  impl_->on_peer = std::move(f);
}
void Client::OnRunControl(std::function<void(RunState, const std::string&)> f) {
  std::lock_guard lock(impl_->mu);
  impl_->on_run = std::move(f);
}
void Client::OnPps(std::function<void(std::uint64_t, std::int64_t)> f) {
  std::lock_guard lock(impl_->mu);
  impl_->on_pps = std::move(f);
}

core::Status Client::RequestRunControl(RunState s) {
  return impl_->Send(msg::RunControlRequest{s});
}

RunState Client::run_state() const {
  std::lock_guard lock(impl_->mu);
  return impl_->run_state;
}
std::uint64_t Client::pps_count() const {
  std::lock_guard lock(impl_->mu);
  return impl_->pps_count;
}
std::vector<PeerEvent> Client::Events() const {
  std::lock_guard lock(impl_->mu);
  return {impl_->events.begin(), impl_->events.end()};
}
std::uint64_t Client::events_dropped() const {
  std::lock_guard lock(impl_->mu);
  return impl_->events_dropped;
}
bool Client::connected() const {
  return impl_->connected.load();
}
const std::string& Client::name() const {
  return impl_->opts.name;
}

}  // namespace fast::hydra
