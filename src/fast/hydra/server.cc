#include "fast/hydra/server.h"

#include <fmt/format.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>
#include <unordered_map>

#include "fast/hydra/net.h"

namespace fast::hydra {
namespace {

// Refusal and log texts quote what a client sent; a client cannot make them long.
std::string Clip(std::string s, std::size_t n = 200) {
  if (s.size() > n) {
    s.resize(n);
    s += "...";
  }
  return s;
}

// Compares without an early exit, so the time taken does not tell how much of a guess was right.
bool SameToken(const std::string& a, const std::string& b) {
  if (a.size() != b.size() || b.empty()) {
    return false;
  }
  unsigned diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i]) ^ static_cast<unsigned char>(b[i]);
  }
  return diff == 0;
}

constexpr const char* kTokenHelp =
    "the run token: give the client FAST_HYDRA_TOKEN, or FAST_HYDRA_TOKEN_FILE naming the file "
    "`fast server --token-file` wrote";

struct ClientRec {
  std::uint32_t id = 0;
  std::string name;
  std::uint32_t pid = 0;
  std::string host_id;
  std::int64_t lease_ns = 5'000'000'000;  // until Hello says otherwise
  std::int64_t last_heard = 0;
  bool welcomed = false;
  bool authenticated = false;
  std::string dead;         // set when the client must be dropped, with the reason
  bool last_words = false;  // send what is queued (a refusal) before closing
  std::uint64_t out_seq = 0;
  // Input: bytes not yet handled start at in_off; the handled front is dropped once it is half.
  std::vector<std::byte> in;
  std::size_t in_off = 0;
  double budget = 0;  // input bytes the client may still send now
  std::int64_t budget_at = 0;
  // Output: queued bytes start at out_off.
  std::vector<std::byte> out;
  std::size_t out_off = 0;
  std::set<std::uint32_t> services;
  std::size_t refusals_logged = 0;
  PacketDecoder decoder;
};

struct ServiceRec {
  std::uint32_t id = 0;
  std::uint32_t client = 0;
  Service service;
  std::string key;
};

enum class LinkState { kOpeningWriter, kOpeningReader, kUp };

struct LinkRec {
  std::uint64_t id = 0;
  std::uint32_t provider_sid = 0;
  std::uint32_t consumer_sid = 0;
  Transport transport = Transport::kAuto;
  LinkSpec spec;
  LinkState state = LinkState::kOpeningWriter;
};

}  // namespace

class ServerCore::Impl {
 public:
  explicit Impl(ServerOptions o) : opts_(std::move(o)) {
    std::random_device rd;
    link_prefix_ = fmt::format("{}-{:08x}", getpid(), rd());
  }

  ServerOptions opts_;
  std::map<std::uint32_t, std::unique_ptr<ClientRec>> clients_;
  std::unordered_map<std::string, std::uint32_t> names_;  // welcomed clients by name
  std::map<std::uint32_t, ServiceRec> services_;
  // Matching indexes: the provider of each key, the consumers of each key, the link of each linked
  // consumer, the links of each service, and refused (provider, consumer) pairs both ways round.
  std::unordered_map<std::string, std::uint32_t> provider_of_;
  std::unordered_map<std::string, std::set<std::uint32_t>> consumers_of_;
  std::unordered_map<std::uint32_t, std::uint64_t> consumer_link_;
  std::unordered_map<std::uint32_t, std::set<std::uint64_t>> links_of_;
  std::set<std::pair<std::uint32_t, std::uint32_t>> refused_;      // (provider sid, consumer sid)
  std::set<std::pair<std::uint32_t, std::uint32_t>> refused_rev_;  // (consumer sid, provider sid)
  std::map<std::uint64_t, LinkRec> links_;
  std::deque<std::string> log_;
  std::vector<Closing> closing_;
  ServerStats stats_;
  std::uint32_t next_client_ = 1;
  std::uint32_t next_service_ = 1;
  std::uint64_t next_link_ = 1;
  std::string link_prefix_;
  RunState run_state_ = RunState::kStopped;
  std::uint64_t run_seq_ = 0;
  std::uint64_t pps_count_ = 0;
  std::int64_t next_pps_ = 0;  // 0 until the first Tick

  void Log(std::string line) {
    if (opts_.log) {
      opts_.log(line);
    }
    log_.push_back(std::move(line));
    while (log_.size() > std::max<std::size_t>(opts_.log_lines, 1)) {
      log_.pop_front();
      ++stats_.log_lines_dropped;
    }
  }

  // A refusal of a request: logged for the first few of each client, counted always.
  void LogRefusal(ClientRec& c, std::string line) {
    if (c.refusals_logged < opts_.refusals_logged_per_client) {
      ++c.refusals_logged;
      Log(std::move(line));
    }
  }

  ClientRec* Find(std::uint32_t id) const {
    auto it = clients_.find(id);
    return it == clients_.end() ? nullptr : it->second.get();
  }

  template <typename T>
  void SendTo(ClientRec& c, const T& m) {
    if (!c.dead.empty()) {
      return;
    }
    const auto bytes = EncodeControl(m, ++c.out_seq);
    const std::size_t queued = c.out.size() - c.out_off;
    if (queued + bytes.size() > opts_.max_output_queue_bytes) {
      c.dead = fmt::format("not reading: {} bytes queued for it (limit {}, max_output_queue_bytes)",
                           queued + bytes.size(), opts_.max_output_queue_bytes);
      ++stats_.dropped_slow;
      c.out.clear();
      c.out_off = 0;
      return;
    }
    if (c.out_off > 0 && c.out_off >= c.out.size() / 2) {
      c.out.erase(c.out.begin(), c.out.begin() + static_cast<long>(c.out_off));
      c.out_off = 0;
    }
    c.out.insert(c.out.end(), bytes.begin(), bytes.end());
    stats_.output_high_water = std::max(stats_.output_high_water, c.out.size() - c.out_off);
  }

  ClientRec* ClientOf(std::uint32_t sid) const {
    auto s = services_.find(sid);
    return s == services_.end() ? nullptr : Find(s->second.client);
  }

  std::uint32_t Open(std::int64_t now) {
    auto c = std::make_unique<ClientRec>();
    c->id = next_client_++;
    c->last_heard = now;
    c->budget = static_cast<double>(opts_.max_input_burst_bytes);
    c->budget_at = now;
    c->decoder = PacketDecoder(DecodeOptions{
        static_cast<std::uint32_t>(opts_.max_frame_bytes - std::min(opts_.max_frame_bytes, kPacketOverhead)),
        std::nullopt});
    const std::uint32_t id = c->id;
    const bool full = clients_.size() >= opts_.max_clients;
    ClientRec& r = *c;
    clients_[id] = std::move(c);
    if (full) {
      ++stats_.refused_full;
      SendTo(r,
             msg::Refused{fmt::format("server full: {} connections (max_clients; fast server --max-clients)",
                                      opts_.max_clients)});
      r.dead = "refused";
      r.last_words = true;
      if (stats_.refused_full <= opts_.refusals_logged_per_client) {
        Log(fmt::format("connection refused: server full ({} connections)", opts_.max_clients));
      }
    }
    return id;
  }

  std::size_t Room(std::uint32_t id) const {
    const ClientRec* c = Find(id);
    if (!c || !c->dead.empty()) {
      return 0;
    }
    const std::size_t held = c->in.size() - c->in_off;
    return held >= opts_.max_input_buffer_bytes ? 0 : opts_.max_input_buffer_bytes - held;
  }

  void Receive(std::uint32_t id, std::span<const std::byte> bytes, std::int64_t now) {
    ClientRec* cp = Find(id);
    if (!cp || !cp->dead.empty() || bytes.empty()) {
      return;
    }
    ClientRec& c = *cp;
    c.last_heard = now;
    const double burst = static_cast<double>(opts_.max_input_burst_bytes);
    c.budget = std::min(
        burst, c.budget + static_cast<double>(opts_.max_input_bytes_per_s) *
                              static_cast<double>(std::max<std::int64_t>(now - c.budget_at, 0)) * 1e-9);
    c.budget_at = now;
    if (static_cast<double>(bytes.size()) > c.budget) {
      c.dead = fmt::format(
          "flooding: more than {} bytes at once or {} bytes/s (max_input_burst_bytes, "
          "max_input_bytes_per_s)",
          opts_.max_input_burst_bytes, opts_.max_input_bytes_per_s);
      ++stats_.dropped_flooding;
      return;
    }
    c.budget -= static_cast<double>(bytes.size());
    const std::size_t room = Room(id);
    if (bytes.size() > room) {  // the caller reads at most Room(); more is a flood all the same
      c.dead =
          fmt::format("more than {} bytes unhandled (max_input_buffer_bytes)", opts_.max_input_buffer_bytes);
      ++stats_.dropped_flooding;
      return;
    }
    if (c.in_off > 0 && c.in_off >= c.in.size() / 2) {
      c.in.erase(c.in.begin(), c.in.begin() + static_cast<long>(c.in_off));
      c.in_off = 0;
    }
    c.in.insert(c.in.end(), bytes.begin(), bytes.end());
    stats_.input_high_water = std::max(stats_.input_high_water, c.in.size() - c.in_off);
    // Whole packets, parsed at an offset: linear in the bytes received whatever they hold.
    while (c.dead.empty()) {
      const std::span<const std::byte> rest = std::span<const std::byte>(c.in).subspan(c.in_off);
      if (rest.size() < kPacketOverhead) {
        break;
      }
      auto le = [&](std::size_t at, int n) {
        std::uint32_t v = 0;
        for (int i = 0; i < n; ++i) {
          v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(rest[at + i])) << (8 * i);
        }
        return v;
      };
      if (le(0, 4) != kPacketMagic || le(4, 2) != kPacketVersion) {
        Decoded d = c.decoder.Decode(rest.first(kPacketOverhead));
        c.dead = fmt::format("corrupt control stream: {}: {}", ToString(*d.reason), d.detail);
        ++stats_.dropped_corrupt;
        break;
      }
      const std::size_t want = kPacketOverhead + le(12, 4);
      if (want > opts_.max_frame_bytes) {
        c.dead = fmt::format("packet of {} bytes above the limit of {} (max_frame_bytes)", want,
                             opts_.max_frame_bytes);
        ++stats_.dropped_oversized;
        break;
      }
      if (rest.size() < want) {
        break;
      }
      Decoded d = c.decoder.Decode(rest.first(want));
      if (!d.ok()) {
        c.dead = fmt::format("corrupt control stream: {}: {}", ToString(*d.reason), d.detail);
        ++stats_.dropped_corrupt;
        break;
      }
      c.in_off += want;
      Handle(c, d.packet);
    }
    if (c.in_off == c.in.size()) {
      c.in.clear();
      c.in_off = 0;
    }
  }

  void Closed(std::uint32_t id, const std::string& reason) {
    if (ClientRec* c = Find(id); c && c->dead.empty()) {
      c->dead = reason;
    }
  }

  template <typename T>
  bool Parse(ClientRec& c, const PacketView& p, T& m) {
    if (auto st = DecodeTyped(p, m); !st.ok()) {
      c.dead = fmt::format("malformed control message: {}", st.message());
      return false;
    }
    return true;
  }

  void RefuseHello(ClientRec& c, const std::string& name, const std::string& why) {
    SendTo(c, msg::Refused{why});
    Log(fmt::format("refused client '{}': {}", Clip(name, 64), why));
    if (c.dead.empty()) {
      c.dead = "refused";
      c.last_words = true;
    }
  }

  void OnHello(ClientRec& c, const PacketView& p) {
    msg::Hello h;
    if (auto st = DecodeTyped(p, h); !st.ok()) {
      // Another protocol's hello has other fields: name the protocol rather than the layout.
      if (p.payload.size() >= 2) {
        const auto proto = static_cast<std::uint16_t>(static_cast<std::uint8_t>(p.payload[0]) |
                                                      (static_cast<std::uint8_t>(p.payload[1]) << 8));
        if (proto != kControlProtocol) {
          RefuseHello(c, "?",
                      fmt::format("client speaks protocol {}, server speaks {}", proto, kControlProtocol));
          return;
        }
      }
      c.dead = fmt::format("malformed control message: {}", st.message());
      return;
    }
    std::string refuse;
    ClientRec* holder = nullptr;
    if (auto it = names_.find(h.name); it != names_.end()) {
      holder = Find(it->second);
      if (holder && !holder->dead.empty()) {
        holder = nullptr;
      }
    }
    const bool authenticated = !h.token.empty() && SameToken(h.token, opts_.token);
    if (h.protocol != kControlProtocol) {
      refuse = fmt::format("client speaks protocol {}, server speaks {}", h.protocol, kControlProtocol);
    } else if (h.name.empty() || h.name.size() > 64) {
      refuse = "client name must have 1 to 64 characters";
    } else if (h.lease_ns < 10'000'000 || h.lease_ns > 3'600'000'000'000) {
      refuse = "lease outside 10 ms..1 h";
    } else if (!h.token.empty() && !authenticated) {
      ++stats_.refused_bad_token;
      refuse = fmt::format("wrong run token (it is not this server's; {})", kTokenHelp);
    } else if (holder && (holder->authenticated || !authenticated)) {
      refuse = fmt::format("client name '{}' is already connected", h.name);
    }
    if (!refuse.empty()) {
      RefuseHello(c, h.name, refuse);
      return;
    }
    if (holder) {  // a listener without the token does not keep a name from one with it
      holder->dead = "its name was taken by a client with the run token";
    }
    c.name = h.name;
    c.pid = h.pid;
    c.host_id = Clip(h.host_id, 256);
    c.lease_ns = h.lease_ns;
    c.welcomed = true;
    c.authenticated = authenticated;
    names_[c.name] = c.id;
    SendTo(c, msg::Welcome{c.id, run_state_, pps_count_});
    Log(fmt::format("client '{}' joined (pid {}){}", c.name, c.pid,
                    authenticated ? "" : " without the run token: it may listen, not declare or control"));
  }

  void Handle(ClientRec& c, const PacketView& p) {
    const std::uint32_t type = p.header.type_id;
    if (!c.welcomed) {
      if (type != msg::kHello) {
        c.dead = "first message was not a hello";
        return;
      }
      OnHello(c, p);
      return;
    }
    switch (type) {
      case msg::kHeartbeat:
        return;
      case msg::kDeclare: {
        msg::Declare d;
        if (Parse(c, p, d)) {
          OnDeclare(c, d);
        }
        return;
      }
      case msg::kWithdraw: {
        msg::Withdraw w;
        if (!Parse(c, p, w)) {
          return;
        }
        auto it = services_.find(w.service_id);
        if (it == services_.end() || it->second.client != c.id) {
          return;
        }
        Log(fmt::format("client '{}' withdrew {} {}", c.name, ToString(it->second.service.role),
                        it->second.key));
        RemoveService(w.service_id, "withdrawn");
        return;
      }
      case msg::kWriterReady: {
        msg::WriterReady r;
        if (Parse(c, p, r)) {
          OnWriterReady(c, r);
        }
        return;
      }
      case msg::kReaderReady: {
        msg::ReaderReady r;
        if (Parse(c, p, r)) {
          OnReaderReady(c, r);
        }
        return;
      }
      case msg::kRunControlRequest: {
        msg::RunControlRequest r;
        if (!Parse(c, p, r)) {
          return;
        }
        if (!c.authenticated) {
          ++stats_.refused_unauthenticated;
          SendTo(c, msg::Refused{fmt::format("run control ({}) needs {}", ToString(r.state), kTokenHelp)});
          LogRefusal(c, fmt::format("client '{}' run control refused: no run token", c.name));
          return;
        }
        if (r.state != RunState::kStopped && r.state != RunState::kRunning && r.state != RunState::kPaused) {
          c.dead = fmt::format("malformed control message: run state {}", static_cast<int>(r.state));
          return;
        }
        SetRunState(r.state, c.name);
        return;
      }
      case msg::kBye:
        c.dead = "left";
        return;
      default:
        c.dead = fmt::format("unexpected control message type 0x{:08x}", type);
        return;
    }
  }

  void OnDeclare(ClientRec& c, const msg::Declare& d) {
    msg::Declared reply{d.request_id, 0, ""};
    const std::string key = Clip(d.service.key(), 80);
    if (!c.authenticated) {
      ++stats_.refused_unauthenticated;
      reply.message = fmt::format("declaring '{}' needs {}", key, kTokenHelp);
    } else if (c.services.size() >= opts_.max_services_per_client) {
      ++stats_.refused_service_limit;
      reply.message = fmt::format(
          "client '{}' holds {} services, the limit (max_services_per_client; fast "
          "server --max-services-per-client)",
          c.name, c.services.size());
    } else if (auto st = Validate(d.service); !st.ok()) {
      reply.message = Clip(st.message(), 300);
    } else if (d.service.role == Role::kProvider) {
      if (auto it = provider_of_.find(key); it != provider_of_.end()) {
        auto* owner = ClientOf(it->second);
        reply.message =
            fmt::format("service '{}' is already provided by '{}'", key, owner ? owner->name : "?");
      }
    }
    if (reply.message.empty()) {
      reply.service_id = next_service_++;
      services_[reply.service_id] = ServiceRec{reply.service_id, c.id, d.service, key};
      c.services.insert(reply.service_id);
      if (d.service.role == Role::kProvider) {
        provider_of_[key] = reply.service_id;
      } else {
        consumers_of_[key].insert(reply.service_id);
      }
      Log(fmt::format("client '{}' declared {} {} ({} v{})", c.name, ToString(d.service.role), key,
                      d.service.type.name, d.service.type.version));
    } else {
      LogRefusal(c, fmt::format("client '{}' declaration refused: {}", c.name, reply.message));
    }
    SendTo(c, reply);
    if (reply.service_id == 0) {
      return;
    }
    if (d.service.role == Role::kConsumer) {
      MatchConsumer(reply.service_id);
    } else if (auto it = consumers_of_.find(key); it != consumers_of_.end()) {
      for (std::uint32_t csid : it->second) {
        MatchConsumer(csid);
      }
    }
  }

  core::Result<Transport> Choose(const ClientRec& p, const Service& ps, const ClientRec& c,
                                 const Service& cs) {
    const bool same_host = p.host_id == c.host_id;
    const bool same_proc = same_host && p.pid == c.pid;
    Transport pref = ps.transport != Transport::kAuto ? ps.transport : cs.transport;
    if (ps.transport != Transport::kAuto && cs.transport != Transport::kAuto &&
        ps.transport != cs.transport) {
      return core::Error{fmt::format("provider '{}' asks for {} but consumer '{}' asks for {}", p.name,
                                     ToString(ps.transport), c.name, ToString(cs.transport))};
    }
    if (pref == Transport::kInproc && !same_proc) {
      return core::Error{fmt::format("inproc needs '{}' and '{}' in one process", p.name, c.name)};
    }
    if (pref == Transport::kShm && !same_host) {
      return core::Error{fmt::format("shm needs '{}' and '{}' on one host", p.name, c.name)};
    }
    if (pref != Transport::kAuto) {
      return pref;
    }
    return same_proc ? Transport::kInproc : same_host ? Transport::kShm : Transport::kDds;
  }

  void Refuse(std::uint32_t psid, std::uint32_t csid, const std::string& message) {
    refused_.insert({psid, csid});
    refused_rev_.insert({csid, psid});
    ClientRec* pc = ClientOf(psid);
    ClientRec* cc = ClientOf(csid);
    Log(fmt::format("match refused: {}", message));
    if (cc) {
      SendTo(*cc, msg::MatchRefused{csid, pc ? pc->name : "", message});
    }
    if (pc) {
      SendTo(*pc, msg::MatchRefused{psid, cc ? cc->name : "", message});
    }
  }

  // Links an unlinked consumer to the provider of its key, if there is one: O(log n).
  void MatchConsumer(std::uint32_t csid) {
    if (consumer_link_.count(csid)) {
      return;
    }
    auto cit = services_.find(csid);
    if (cit == services_.end()) {
      return;
    }
    const ServiceRec& cs = cit->second;
    auto pit = provider_of_.find(cs.key);
    if (pit == provider_of_.end()) {
      return;
    }
    const std::uint32_t psid = pit->second;
    const ServiceRec& ps = services_.at(psid);
    if (refused_.count({psid, csid})) {
      return;
    }
    ClientRec* pc = ClientOf(psid);
    ClientRec* cc = ClientOf(csid);
    if (!pc || !cc || !pc->dead.empty() || !cc->dead.empty()) {
      return;
    }
    if (ps.service.type != cs.service.type) {
      Refuse(psid, csid,
             fmt::format("service '{}': consumer '{}' wants {} v{} but provider '{}' offers {} v{}", cs.key,
                         cc->name, cs.service.type.name, cs.service.type.version, pc->name,
                         ps.service.type.name, ps.service.type.version));
      return;
    }
    auto t = Choose(*pc, ps.service, *cc, cs.service);
    if (!t.ok()) {
      Refuse(psid, csid, fmt::format("service '{}': {}", cs.key, t.error().message));
      return;
    }
    LinkRec l;
    l.id = next_link_++;
    l.provider_sid = psid;
    l.consumer_sid = csid;
    l.transport = *t;
    l.spec.name = fmt::format("{}-L{}", link_prefix_, l.id);
    l.spec.delivery = cs.service.delivery;
    l.spec.max_message_bytes = ps.service.max_payload + static_cast<std::uint32_t>(kPacketOverhead);
    l.spec.depth = cs.service.depth;
    l.spec.lease_ns = std::min(ps.service.lease_ns, cs.service.lease_ns);
    l.spec.send_timeout_ns = opts_.send_timeout_ns;
    l.spec.dds_domain = opts_.dds_domain;
    msg::OpenWriter ow;
    ow.link_id = l.id;
    ow.service_id = psid;
    ow.transport = l.transport;
    ow.spec = l.spec;
    ow.peer = cc->name;
    links_[l.id] = l;
    links_of_[psid].insert(l.id);
    links_of_[csid].insert(l.id);
    consumer_link_[csid] = l.id;
    SendTo(*pc, ow);
  }

  void EraseLink(std::uint64_t id) {
    auto it = links_.find(id);
    if (it == links_.end()) {
      return;
    }
    for (std::uint32_t sid : {it->second.provider_sid, it->second.consumer_sid}) {
      if (auto l = links_of_.find(sid); l != links_of_.end()) {
        l->second.erase(id);
        if (l->second.empty()) {
          links_of_.erase(l);
        }
      }
    }
    if (auto c = consumer_link_.find(it->second.consumer_sid); c != consumer_link_.end() && c->second == id) {
      consumer_link_.erase(c);
    }
    links_.erase(it);
  }

  void OnWriterReady(ClientRec& from, const msg::WriterReady& r) {
    auto it = links_.find(r.link_id);
    if (it == links_.end() || it->second.state != LinkState::kOpeningWriter) {
      return;
    }
    LinkRec& l = it->second;
    ClientRec* pc = ClientOf(l.provider_sid);
    if (pc != &from) {  // only the provider speaks for the writer end
      return;
    }
    ClientRec* cc = ClientOf(l.consumer_sid);
    if (!cc) {  // the consumer went away meanwhile: close the writer the provider just opened
      SendTo(*pc, msg::LinkDown{l.id, "", "consumer gone"});
      EraseLink(l.id);
      return;
    }
    if (!r.error.empty()) {
      const std::uint32_t p = l.provider_sid, c = l.consumer_sid;
      EraseLink(l.id);
      Refuse(p, c, fmt::format("provider '{}' could not open the writer: {}", pc->name, Clip(r.error)));
      return;
    }
    l.state = LinkState::kOpeningReader;
    msg::OpenReader orr;
    orr.link_id = l.id;
    orr.service_id = l.consumer_sid;
    orr.transport = l.transport;
    orr.spec = l.spec;
    orr.peer = pc->name;
    SendTo(*cc, orr);
  }

  void OnReaderReady(ClientRec& from, const msg::ReaderReady& r) {
    auto it = links_.find(r.link_id);
    if (it == links_.end() || it->second.state != LinkState::kOpeningReader) {
      return;
    }
    LinkRec& l = it->second;
    ClientRec* cc = ClientOf(l.consumer_sid);
    if (cc != &from) {  // only the consumer speaks for the reader end
      return;
    }
    ClientRec* pc = ClientOf(l.provider_sid);
    if (!r.error.empty() || !pc) {
      if (pc) {
        SendTo(*pc, msg::LinkDown{l.id, cc->name, "reader failed: " + Clip(r.error)});
      }
      const std::uint32_t p = l.provider_sid, c = l.consumer_sid;
      EraseLink(l.id);
      Refuse(p, c, fmt::format("consumer '{}' could not open the reader: {}", cc->name, Clip(r.error)));
      return;
    }
    l.state = LinkState::kUp;
    SendTo(*pc, msg::LinkUp{l.id});
    Log(fmt::format("link {} {}: '{}' -> '{}' over {}", l.id, services_.at(l.provider_sid).key, pc->name,
                    cc->name, ToString(l.transport)));
  }

  // Removes a service and every link it is an end of, telling the other ends.
  void RemoveService(std::uint32_t sid, const std::string& reason) {
    auto sit = services_.find(sid);
    if (sit == services_.end()) {
      return;
    }
    ClientRec* owner = ClientOf(sid);
    const std::string owner_name = owner ? owner->name : "";
    if (auto ls = links_of_.find(sid); ls != links_of_.end()) {
      const std::vector<std::uint64_t> ids(ls->second.begin(), ls->second.end());
      for (std::uint64_t id : ids) {
        const LinkRec& l = links_.at(id);
        const std::uint32_t other = l.provider_sid == sid ? l.consumer_sid : l.provider_sid;
        if (ClientRec* oc = ClientOf(other)) {
          SendTo(*oc, msg::LinkDown{id, owner_name, reason});
        }
        EraseLink(id);
      }
    }
    auto drop_pairs = [sid](auto& forward, auto& backward) {
      auto lo = forward.lower_bound({sid, 0});
      auto hi = forward.lower_bound({sid + 1, 0});
      for (auto it = lo; it != hi; ++it) {
        backward.erase({it->second, it->first});
      }
      forward.erase(lo, hi);
    };
    drop_pairs(refused_, refused_rev_);
    drop_pairs(refused_rev_, refused_);
    const ServiceRec& s = sit->second;
    if (s.service.role == Role::kProvider) {
      if (auto p = provider_of_.find(s.key); p != provider_of_.end() && p->second == sid) {
        provider_of_.erase(p);
      }
    } else if (auto c = consumers_of_.find(s.key); c != consumers_of_.end()) {
      c->second.erase(sid);
      if (c->second.empty()) {
        consumers_of_.erase(c);
      }
    }
    if (owner) {
      owner->services.erase(sid);
    }
    services_.erase(sit);
  }

  void DropDead() {
    // Until stable: telling peers may find more dead connections.
    for (;;) {
      std::vector<std::uint32_t> dead;
      for (auto& [id, c] : clients_) {
        if (!c->dead.empty()) {
          dead.push_back(id);
        }
      }
      if (dead.empty()) {
        return;
      }
      for (std::uint32_t id : dead) {
        auto it = clients_.find(id);
        ClientRec& c = *it->second;
        const std::string name = c.name;
        const std::string reason = c.dead;
        const bool welcomed = c.welcomed;
        if (welcomed) {
          Log(fmt::format("client '{}' lost: {}", name, reason));
          const std::vector<std::uint32_t> sids(c.services.begin(), c.services.end());
          for (auto sid : sids) {
            RemoveService(sid, reason);  // peers hear the name while it is still known
          }
          if (auto n = names_.find(name); n != names_.end() && n->second == id) {
            names_.erase(n);
          }
        } else if (reason != "refused") {
          Log(fmt::format("connection dropped before hello: {}", reason));
        }
        Closing closing{id, {}};
        if (c.last_words) {
          closing.last_words.assign(c.out.begin() + static_cast<long>(c.out_off), c.out.end());
        }
        closing_.push_back(std::move(closing));
        clients_.erase(it);
        if (welcomed) {
          for (auto& [oid, other] : clients_) {
            if (other->welcomed) {
              SendTo(*other, msg::ClientGone{name, reason});
            }
          }
        }
      }
    }
  }

  void Tick(std::int64_t now) {
    for (auto& [id, c] : clients_) {
      if (c->dead.empty() && now - c->last_heard > c->lease_ns) {
        c->dead = fmt::format("silent for {} ms (lease {} ms)", (now - c->last_heard) / 1'000'000,
                              c->lease_ns / 1'000'000);
      }
    }
    DropDead();
    if (opts_.pps_period_ns <= 0) {
      return;
    }
    if (next_pps_ == 0) {
      next_pps_ = now + opts_.pps_period_ns;
      return;
    }
    if (now >= next_pps_) {
      ++pps_count_;
      const msg::Pps p{pps_count_, WallNs()};
      for (auto& [id, c] : clients_) {
        if (c->welcomed) {
          SendTo(*c, p);
        }
      }
      next_pps_ += opts_.pps_period_ns;
      if (next_pps_ < now) {
        next_pps_ = now + opts_.pps_period_ns;  // after a stall, do not burst
      }
      DropDead();
    }
  }

  void SetRunState(RunState s, const std::string& by) {
    run_state_ = s;
    ++run_seq_;
    Log(fmt::format("run control: {} (by '{}')", ToString(s), by));
    for (auto& [id, c] : clients_) {
      if (c->welcomed) {
        SendTo(*c, msg::RunControl{s, run_seq_, by});
      }
    }
  }
};

// ---- ServerCore ----

ServerCore::ServerCore(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  FAST_CHECK(!impl_->opts_.token.empty(), "ServerCore needs a run token");
}
ServerCore::~ServerCore() = default;

std::uint32_t ServerCore::Open(std::int64_t now_ns) {
  return impl_->Open(now_ns);
}
std::size_t ServerCore::Room(std::uint32_t conn) const {
  return impl_->Room(conn);
}
void ServerCore::Receive(std::uint32_t conn, std::span<const std::byte> bytes, std::int64_t now_ns) {
  impl_->Receive(conn, bytes, now_ns);
}
void ServerCore::Closed(std::uint32_t conn, const std::string& reason) {
  impl_->Closed(conn, reason);
}
void ServerCore::Tick(std::int64_t now_ns) {
  impl_->Tick(now_ns);
}
std::int64_t ServerCore::NextDue() const {
  return impl_->opts_.pps_period_ns > 0 && impl_->next_pps_ != 0 ? impl_->next_pps_ : INT64_MAX;
}

std::span<const std::byte> ServerCore::Output(std::uint32_t conn) const {
  const ClientRec* c = impl_->Find(conn);
  if (!c || !c->dead.empty()) {
    return {};
  }
  return std::span<const std::byte>(c->out).subspan(c->out_off);
}

void ServerCore::Sent(std::uint32_t conn, std::size_t n) {
  ClientRec* c = impl_->Find(conn);
  if (!c) {
    return;
  }
  c->out_off = std::min(c->out.size(), c->out_off + n);
  if (c->out_off == c->out.size()) {
    c->out.clear();
    c->out_off = 0;
  }
}

std::vector<ServerCore::Closing> ServerCore::TakeClosing() {
  impl_->DropDead();
  std::vector<Closing> out;
  out.swap(impl_->closing_);
  return out;
}

std::vector<std::uint32_t> ServerCore::Connections() const {
  std::vector<std::uint32_t> out;
  out.reserve(impl_->clients_.size());
  for (auto& [id, c] : impl_->clients_) {
    out.push_back(id);
  }
  return out;
}

void ServerCore::SetRunState(RunState s, const std::string& by) {
  impl_->SetRunState(s, by);
  impl_->DropDead();
}

RunState ServerCore::run_state() const {
  return impl_->run_state_;
}

std::vector<std::string> ServerCore::Clients() const {
  std::vector<std::string> out;
  for (auto& [id, c] : impl_->clients_) {
    if (c->welcomed) {
      out.push_back(c->name);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<LinkInfo> ServerCore::Links() const {
  std::vector<LinkInfo> out;
  for (auto& [id, l] : impl_->links_) {
    LinkInfo i;
    i.link_id = id;
    auto ps = impl_->services_.find(l.provider_sid);
    i.service = ps == impl_->services_.end() ? "" : ps->second.key;
    ClientRec* p = impl_->ClientOf(l.provider_sid);
    ClientRec* c = impl_->ClientOf(l.consumer_sid);
    i.provider = p ? p->name : "";
    i.consumer = c ? c->name : "";
    i.transport = l.transport;
    i.up = l.state == LinkState::kUp;
    out.push_back(i);
  }
  return out;
}

std::vector<std::string> ServerCore::Log() const {
  return {impl_->log_.begin(), impl_->log_.end()};
}

void ServerCore::Log(std::string line) {
  impl_->Log(std::move(line));
}

ServerStats ServerCore::stats() const {
  ServerStats s = impl_->stats_;
  s.services = impl_->services_.size();
  s.links = impl_->links_.size();
  return s;
}

const ServerOptions& ServerCore::options() const {
  return impl_->opts_;
}

// ---- Server: the core behind a poll loop ----

class Server::Impl {
 public:
  explicit Impl(ServerOptions o) : core_(std::move(o)) {}

  ServerCore core_;
  UniqueFd listen_fd_;
  UniqueFd wake_fd_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::map<std::uint32_t, UniqueFd> fds_;
  std::map<std::uint32_t, std::size_t> recent_;  // bytes read lately (halved each round it sends)
  std::vector<std::string> remove_at_stop_;

  // Bytes read in one round from all connections together: a round, and so the wait of the PPS
  // and of every other client, stays short however many clients flood.
  static constexpr std::size_t kRoundBytes = 128 * 1024;
  static constexpr std::size_t kReadBytes = 64 * 1024;  // from one connection in one round

  void Run() {
    std::vector<pollfd> fds;
    std::vector<std::uint32_t> ids;
    std::vector<std::pair<std::size_t, std::size_t>> ready;  // (recent bytes, index in fds)
    std::vector<std::byte> buf(kReadBytes);
    {
      std::lock_guard lock(mu_);
      core_.Tick(MonotonicNs());
    }
    while (!stop_.load()) {
      std::int64_t wait_ns = 10'000'000;
      {
        std::lock_guard lock(mu_);
        fds.clear();
        ids.clear();
        fds.push_back({listen_fd_.get(), POLLIN, 0});
        fds.push_back({wake_fd_.get(), POLLIN, 0});
        for (auto& [id, fd] : fds_) {
          short events = core_.Room(id) > 0 ? POLLIN : 0;
          if (!core_.Output(id).empty()) {
            events |= POLLOUT;
          }
          fds.push_back({fd.get(), events, 0});
          ids.push_back(id);
        }
        const std::int64_t due = core_.NextDue();
        if (due != INT64_MAX) {
          wait_ns = std::clamp<std::int64_t>(due - MonotonicNs(), 0, wait_ns);
        }
      }
      const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000),
                        static_cast<long>(wait_ns % 1'000'000'000)};
      const int n = ppoll(fds.data(), fds.size(), &ts, nullptr);
      std::lock_guard lock(mu_);
      core_.Tick(MonotonicNs());  // the PPS first, if due
      FlushAndClose();
      if (n > 0) {
        if (fds[1].revents & POLLIN) {
          std::uint64_t v;
          (void)!read(wake_fd_.get(), &v, sizeof v);
        }
        if (fds[0].revents & POLLIN) {
          Accept();
        }
        // The connections that sent least lately first, each answered at once: a well-behaved
        // client waits for no flooder's packets.
        ready.clear();
        for (std::size_t i = 2; i < fds.size(); ++i) {
          if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) {
            ready.emplace_back(recent_[ids[i - 2]], i);
          }
        }
        std::sort(ready.begin(), ready.end());
        const std::size_t share = ready.empty()
                                      ? kReadBytes
                                      : std::clamp<std::size_t>(kRoundBytes / ready.size(), 4096, kReadBytes);
        for (auto [recent, i] : ready) {
          const std::uint32_t id = ids[i - 2];
          recent_[id] = recent / 2 + ReadFrom(id, fds[i].fd, buf, share);
          Flush(id);
        }
      }
      core_.Tick(MonotonicNs());
      FlushAndClose();
    }
  }

  void Accept() {
    for (int k = 0; k < 64; ++k) {  // at most this many per round: the others wait in the backlog
      const int fd = accept4(listen_fd_.get(), nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd < 0) {
        return;
      }
      SetNoDelay(fd);
      fds_[core_.Open(MonotonicNs())] = UniqueFd(fd);
    }
  }

  // One read per connection per round, of at most what the core takes: a client that never stops
  // sending cannot keep the loop from the PPS or the other clients.
  // Returns the number of bytes read.
  std::size_t ReadFrom(std::uint32_t id, int fd, std::vector<std::byte>& buf, std::size_t most) {
    const std::size_t room = std::min({core_.Room(id), buf.size(), most});
    if (room == 0) {
      return 0;
    }
    const ssize_t n = recv(fd, buf.data(), room, MSG_DONTWAIT);
    if (n > 0) {
      core_.Receive(id, std::span(buf).first(static_cast<std::size_t>(n)), MonotonicNs());
      return static_cast<std::size_t>(n);
    }
    if (n == 0) {
      core_.Closed(id, "connection closed");
    } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      core_.Closed(id, fmt::format("connection error: {}", std::strerror(errno)));
    }
    return 0;
  }

  void Flush(std::uint32_t id) {
    auto it = fds_.find(id);
    const auto out = core_.Output(id);
    if (it == fds_.end() || out.empty()) {
      return;
    }
    const ssize_t n = send(it->second.get(), out.data(), out.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n > 0) {
      core_.Sent(id, static_cast<std::size_t>(n));
    } else if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      core_.Closed(id, fmt::format("send: {}", std::strerror(errno)));
    }
  }

  // Non-blocking sends of what is queued; what the socket does not take waits in the core's queue.
  void FlushAndClose() {
    for (auto& [id, fd] : fds_) {
      Flush(id);
    }
    for (auto& c : core_.TakeClosing()) {
      recent_.erase(c.conn);
      auto it = fds_.find(c.conn);
      if (it == fds_.end()) {
        continue;
      }
      if (!c.last_words.empty()) {
        (void)!send(it->second.get(), c.last_words.data(), c.last_words.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
      }
      fds_.erase(it);
    }
  }
};

namespace {

core::Status CheckOptions(const ServerOptions& o) {
  auto bad = [](const char* key, std::string what) { return core::Error{std::move(what), key}; };
  if (o.max_frame_bytes < kPacketOverhead + 512 || o.max_frame_bytes > kControlMaxPayload + kPacketOverhead) {
    return bad("max_frame_bytes", fmt::format("max_frame_bytes {} outside {}..{}", o.max_frame_bytes,
                                              kPacketOverhead + 512, kControlMaxPayload + kPacketOverhead));
  }
  if (o.max_input_buffer_bytes < 2 * o.max_frame_bytes) {
    return bad("max_input_buffer_bytes",
               fmt::format("max_input_buffer_bytes {} below twice max_frame_bytes ({})",
                           o.max_input_buffer_bytes, 2 * o.max_frame_bytes));
  }
  if (o.max_input_burst_bytes < o.max_input_buffer_bytes) {
    return bad("max_input_burst_bytes",
               fmt::format("max_input_burst_bytes {} below max_input_buffer_bytes {}",
                           o.max_input_burst_bytes, o.max_input_buffer_bytes));
  }
  if (o.max_input_bytes_per_s == 0) {
    return bad("max_input_bytes_per_s", "max_input_bytes_per_s must be above 0");
  }
  if (o.max_output_queue_bytes < o.max_frame_bytes) {
    return bad("max_output_queue_bytes", fmt::format("max_output_queue_bytes {} below max_frame_bytes {}",
                                                     o.max_output_queue_bytes, o.max_frame_bytes));
  }
  if (o.max_clients == 0) {
    return bad("max_clients", "max_clients must be above 0");
  }
  if (o.token.size() > 256) {
    return bad("token", "token longer than 256 characters");
  }
  return {};
}

// The servers of this process by listen address, for InProcessToken.
std::mutex g_local_mu;
std::map<std::pair<std::string, std::uint16_t>, std::string> g_local_tokens;

}  // namespace

std::string InProcessToken(const std::string& host, std::uint16_t port) {
  std::lock_guard lock(g_local_mu);
  auto it = g_local_tokens.find({host, port});
  return it == g_local_tokens.end() ? "" : it->second;
}

core::Result<std::unique_ptr<Server>> Server::Start(ServerOptions options) {
  if (auto st = CheckOptions(options); !st.ok()) {
    return st.error();
  }
  auto where = ParseHostPort(options.listen, kDefaultServerPort);
  if (!where.ok()) {
    return where.error();
  }
  if (options.token.empty()) {
    auto t = NewToken();
    if (!t.ok()) {
      return t.error();
    }
    options.token = *t;
  }
  const std::string token = options.token;
  const std::string token_file = options.token_file;
  const bool runtime_file = options.runtime_token_file;
  auto impl = std::make_unique<Impl>(std::move(options));
  auto fd = ListenTcp(*where);
  if (!fd.ok()) {
    return fd.error();
  }
  impl->listen_fd_ = std::move(fd).value();
  SetNonBlocking(impl->listen_fd_.get());
  impl->wake_fd_ = UniqueFd(eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
  std::unique_ptr<Server> s(new Server());
  s->port_ = LocalPort(impl->listen_fd_.get());
  s->host_ = where->host;
  s->token_ = token;
  if (!token_file.empty()) {
    if (auto st = WriteTokenFile(token_file, token); !st.ok()) {
      return st.error();
    }
    impl->remove_at_stop_.push_back(token_file);
    impl->core_.Log(fmt::format("run token written to {} (mode 0600)", token_file));
  }
  if (runtime_file) {
    const std::string path = RuntimeTokenPath(s->host_, s->port_, true);
    if (path.empty()) {
      impl->core_.Log("run token not written for local clients: no private runtime directory");
    } else if (auto st = WriteTokenFile(path, token); !st.ok()) {
      impl->core_.Log("run token not written for local clients: " + st.message());
    } else {
      s->runtime_token_path_ = path;
      impl->remove_at_stop_.push_back(path);
      impl->core_.Log(fmt::format("run token for this user's clients on this host in {}", path));
    }
  }
  {
    std::lock_guard lock(g_local_mu);
    g_local_tokens[{s->host_, s->port_}] = token;
  }
  impl->core_.Log(fmt::format("server listening on {}:{}", s->host_, s->port_));
  Impl* raw = impl.get();
  s->impl_ = std::move(impl);
  raw->thread_ = std::thread([raw] { raw->Run(); });
  return s;
}

Server::~Server() {
  if (!impl_) {
    return;
  }
  {
    std::lock_guard lock(g_local_mu);
    g_local_tokens.erase({host_, port_});
  }
  impl_->stop_ = true;
  std::uint64_t one = 1;
  (void)!write(impl_->wake_fd_.get(), &one, sizeof one);
  impl_->thread_.join();
  for (const auto& f : impl_->remove_at_stop_) {
    (void)unlink(f.c_str());
  }
}

std::string Server::address() const {
  return fmt::format("{}:{}", host_ == "0.0.0.0" ? "127.0.0.1" : host_, port_);
}

void Server::SetRunState(RunState s) {
  {
    std::lock_guard lock(impl_->mu_);
    impl_->core_.SetRunState(s, "server");
  }
  std::uint64_t one = 1;  // the loop sends it now rather than at its next round
  (void)!write(impl_->wake_fd_.get(), &one, sizeof one);
}

RunState Server::run_state() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->core_.run_state();
}

std::vector<std::string> Server::Clients() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->core_.Clients();
}

std::vector<LinkInfo> Server::Links() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->core_.Links();
}

std::vector<std::string> Server::Log() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->core_.Log();
}

ServerStats Server::stats() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->core_.stats();
}

}  // namespace fast::hydra
