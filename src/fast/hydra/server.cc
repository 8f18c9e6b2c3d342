#include "fast/hydra/server.h"

#include <fmt/format.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "fast/hydra/net.h"

namespace fast::hydra {
namespace {

struct ClientRec {
  std::uint32_t id = 0;
  UniqueFd fd;
  std::string name;
  std::uint32_t pid = 0;
  std::string host_id;
  std::int64_t lease_ns = kDefaultLeaseNs;
  std::int64_t last_heard = 0;
  FrameAssembler frames;
  bool welcomed = false;
  std::string dead;  // set when the client must be dropped, with the reason
  std::uint64_t out_seq = 0;
};

struct ServiceRec {
  std::uint32_t id = 0;
  std::uint32_t client = 0;
  Service service;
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

class Server::Impl {
 public:
  explicit Impl(ServerOptions o) : opts_(std::move(o)) {}

  ServerOptions opts_;
  UniqueFd listen_fd_;
  UniqueFd wake_fd_;
  std::thread thread_;
  std::atomic<bool> stop_{false};

  mutable std::mutex mu_;
  std::map<std::uint32_t, std::unique_ptr<ClientRec>> clients_;
  std::map<std::uint32_t, ServiceRec> services_;
  std::map<std::uint64_t, LinkRec> links_;
  std::set<std::pair<std::uint32_t, std::uint32_t>> refused_;  // (provider sid, consumer sid)
  std::vector<std::string> log_;
  std::uint32_t next_client_ = 1;
  std::uint32_t next_service_ = 1;
  std::uint64_t next_link_ = 1;
  std::string link_prefix_;
  RunState run_state_ = RunState::kStopped;
  std::uint64_t run_seq_ = 0;
  std::uint64_t pps_count_ = 0;
  std::int64_t next_pps_ = 0;

  void Log(std::string line) {
    if (opts_.log) {
      opts_.log(line);
    }
    log_.push_back(std::move(line));
  }

  template <typename T>
  void SendTo(ClientRec& c, const T& m) {
    if (!c.dead.empty()) {
      return;
    }
    auto bytes = EncodeControl(m, ++c.out_seq);
    if (auto st = WriteAll(c.fd.get(), bytes); !st.ok()) {
      c.dead = st.message();
    }
  }

  ClientRec* ClientOf(std::uint32_t sid) {
    auto s = services_.find(sid);
    if (s == services_.end()) {
      return nullptr;
    }
    auto c = clients_.find(s->second.client);
    return c == clients_.end() ? nullptr : c->second.get();
  }

  void Run() {
    std::vector<pollfd> fds;
    std::vector<std::uint32_t> ids;
    std::vector<std::byte> buf(std::size_t{64} * 1024);
    next_pps_ = MonotonicNs() + opts_.pps_period_ns;
    while (!stop_.load()) {
      {
        std::lock_guard lock(mu_);
        fds.clear();
        ids.clear();
        fds.push_back({listen_fd_.get(), POLLIN, 0});
        fds.push_back({wake_fd_.get(), POLLIN, 0});
        for (auto& [id, c] : clients_) {
          fds.push_back({c->fd.get(), POLLIN, 0});
          ids.push_back(id);
        }
      }
      int timeout_ms = 10;
      if (opts_.pps_period_ns > 0) {
        const std::int64_t until = (next_pps_ - MonotonicNs()) / 1'000'000;
        timeout_ms = static_cast<int>(std::clamp<std::int64_t>(until, 0, 10));
      }
      const int n = poll(fds.data(), fds.size(), timeout_ms);
      std::lock_guard lock(mu_);
      if (n > 0) {
        if (fds[1].revents & POLLIN) {
          std::uint64_t v;
          (void)!read(wake_fd_.get(), &v, sizeof v);
        }
        if (fds[0].revents & POLLIN) {
          Accept();
        }
        for (std::size_t i = 2; i < fds.size(); ++i) {
          if (fds[i].revents == 0) {
            continue;
          }
          auto it = clients_.find(ids[i - 2]);
          if (it == clients_.end()) {
            continue;
          }
          ReadFrom(*it->second, buf);
        }
      }
      const std::int64_t now = MonotonicNs();
      for (auto& [id, c] : clients_) {
        if (c->dead.empty() && now - c->last_heard > c->lease_ns) {
          c->dead = fmt::format("silent for {} ms (lease {} ms)", (now - c->last_heard) / 1'000'000,
                                c->lease_ns / 1'000'000);
        }
      }
      DropDead();
      if (opts_.pps_period_ns > 0 && now >= next_pps_) {
        ++pps_count_;
        msg::Pps p{pps_count_, WallNs()};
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
  }

  void Accept() {
    for (;;) {
      const int fd = accept4(listen_fd_.get(), nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd < 0) {
        return;
      }
      SetNoDelay(fd);
      auto c = std::make_unique<ClientRec>();
      c->id = next_client_++;
      c->fd = UniqueFd(fd);
      c->last_heard = MonotonicNs();
      c->lease_ns = 5'000'000'000;  // until Hello says otherwise
      clients_[c->id] = std::move(c);
    }
  }

  void ReadFrom(ClientRec& c, std::vector<std::byte>& buf) {
    std::string closed;  // why the connection ended, once what arrived before it is handled
    for (;;) {
      const ssize_t n = recv(c.fd.get(), buf.data(), buf.size(), 0);
      if (n == 0) {
        closed = "connection closed";
        break;
      }
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) {
          break;
        }
        if (errno == EINTR) {
          continue;
        }
        closed = fmt::format("connection error: {}", std::strerror(errno));
        break;
      }
      c.last_heard = MonotonicNs();
      c.frames.Append(std::span(buf).first(static_cast<std::size_t>(n)));
    }
    // Messages sent just before a close (a withdrawal, a goodbye) still count.
    while (c.dead.empty()) {
      auto next = c.frames.Next();
      if (!next.ok()) {
        c.dead = next.error().message;
        break;
      }
      if (!next->has_value()) {
        break;
      }
      Handle(c, **next);
    }
    if (c.dead.empty() && !closed.empty()) {
      c.dead = closed;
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

  void Handle(ClientRec& c, const PacketView& p) {
    const std::uint32_t type = p.header.type_id;
    if (!c.welcomed) {
      msg::Hello h;
      if (type != msg::kHello) {
        c.dead = "first message was not a hello";
        return;
      }
      if (!Parse(c, p, h)) {
        return;
      }
      std::string refuse;
      if (h.protocol != kControlProtocol) {
        refuse = fmt::format("client speaks protocol {}, server speaks {}", h.protocol, kControlProtocol);
      } else if (h.name.empty() || h.name.size() > 64) {
        refuse = "client name must have 1 to 64 characters";
      } else if (h.lease_ns < 10'000'000 || h.lease_ns > 3'600'000'000'000) {
        refuse = "lease outside 10 ms..1 h";
      } else {
        for (auto& [id, other] : clients_) {
          if (other->welcomed && other->dead.empty() && other->name == h.name) {
            refuse = fmt::format("client name '{}' is already connected", h.name);
          }
        }
      }
      if (!refuse.empty()) {
        SendTo(c, msg::Refused{refuse});
        Log(fmt::format("refused client '{}': {}", h.name, refuse));
        c.dead = "refused";
        return;
      }
      c.name = h.name;
      c.pid = h.pid;
      c.host_id = h.host_id;
      c.lease_ns = h.lease_ns;
      c.welcomed = true;
      SendTo(c, msg::Welcome{c.id, run_state_, pps_count_});
      Log(fmt::format("client '{}' joined (pid {})", c.name, c.pid));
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
                        it->second.service.key()));
        RemoveService(w.service_id, "withdrawn");
        Rematch();
        return;
      }
      case msg::kWriterReady: {
        msg::WriterReady r;
        if (Parse(c, p, r)) {
          OnWriterReady(r);
        }
        return;
      }
      case msg::kReaderReady: {
        msg::ReaderReady r;
        if (Parse(c, p, r)) {
          OnReaderReady(r);
        }
        return;
      }
      case msg::kRunControlRequest: {
        msg::RunControlRequest r;
        if (Parse(c, p, r)) {
          SetRunStateLocked(r.state, c.name);
        }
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
    if (auto st = Validate(d.service); !st.ok()) {
      reply.message = st.message();
    } else if (d.service.role == Role::kProvider) {
      for (auto& [sid, s] : services_) {
        if (s.service.role == Role::kProvider && s.service.key() == d.service.key()) {
          auto* owner = ClientOf(sid);
          reply.message = fmt::format("service '{}' is already provided by '{}'", d.service.key(),
                                      owner ? owner->name : "?");
        }
      }
    }
    if (reply.message.empty()) {
      reply.service_id = next_service_++;
      services_[reply.service_id] = ServiceRec{reply.service_id, c.id, d.service};
      Log(fmt::format("client '{}' declared {} {} ({} v{})", c.name, ToString(d.service.role),
                      d.service.key(), d.service.type.name, d.service.type.version));
    } else {
      Log(fmt::format("client '{}' declaration refused: {}", c.name, reply.message));
    }
    SendTo(c, reply);
    if (reply.service_id != 0) {
      Rematch();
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

  void Rematch() {
    std::set<std::uint32_t> linked;
    for (auto& [id, l] : links_) {
      linked.insert(l.consumer_sid);
    }
    for (auto& [csid, cs] : services_) {
      if (cs.service.role != Role::kConsumer || linked.count(csid)) {
        continue;
      }
      for (auto& [psid, ps] : services_) {
        if (ps.service.role != Role::kProvider || ps.service.key() != cs.service.key()) {
          continue;
        }
        if (refused_.count({psid, csid})) {
          continue;
        }
        ClientRec* pc = ClientOf(psid);
        ClientRec* cc = ClientOf(csid);
        if (!pc || !cc || !pc->dead.empty() || !cc->dead.empty()) {
          continue;
        }
        if (ps.service.type != cs.service.type) {
          Refuse(psid, csid,
                 fmt::format("service '{}': consumer '{}' wants {} v{} but provider '{}' offers {} v{}",
                             cs.service.key(), cc->name, cs.service.type.name, cs.service.type.version,
                             pc->name, ps.service.type.name, ps.service.type.version));
          continue;
        }
        auto t = Choose(*pc, ps.service, *cc, cs.service);
        if (!t.ok()) {
          Refuse(psid, csid, fmt::format("service '{}': {}", cs.service.key(), t.error().message));
          continue;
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
        SendTo(*pc, ow);
        break;
      }
    }
  }

  void OnWriterReady(const msg::WriterReady& r) {
    auto it = links_.find(r.link_id);
    if (it == links_.end() || it->second.state != LinkState::kOpeningWriter) {
      return;
    }
    LinkRec& l = it->second;
    ClientRec* pc = ClientOf(l.provider_sid);
    ClientRec* cc = ClientOf(l.consumer_sid);
    if (!cc) {  // the consumer went away meanwhile: close the writer the provider just opened
      if (pc) {
        SendTo(*pc, msg::LinkDown{l.id, "", "consumer gone"});
      }
      links_.erase(it);
      return;
    }
    if (!r.error.empty()) {
      const std::uint32_t p = l.provider_sid, c = l.consumer_sid;
      links_.erase(it);
      Refuse(p, c, fmt::format("provider '{}' could not open the writer: {}", pc ? pc->name : "?", r.error));
      return;
    }
    l.state = LinkState::kOpeningReader;
    msg::OpenReader orr;
    orr.link_id = l.id;
    orr.service_id = l.consumer_sid;
    orr.transport = l.transport;
    orr.spec = l.spec;
    orr.peer = pc ? pc->name : "";
    SendTo(*cc, orr);
  }

  void OnReaderReady(const msg::ReaderReady& r) {
    auto it = links_.find(r.link_id);
    if (it == links_.end() || it->second.state != LinkState::kOpeningReader) {
      return;
    }
    LinkRec& l = it->second;
    ClientRec* pc = ClientOf(l.provider_sid);
    ClientRec* cc = ClientOf(l.consumer_sid);
    if (!r.error.empty() || !pc) {
      if (pc) {
        SendTo(*pc, msg::LinkDown{l.id, cc ? cc->name : "", "reader failed: " + r.error});
      }
      const std::uint32_t p = l.provider_sid, c = l.consumer_sid;
      links_.erase(it);
      Refuse(p, c, fmt::format("consumer '{}' could not open the reader: {}", cc ? cc->name : "?", r.error));
      return;
    }
    l.state = LinkState::kUp;
    SendTo(*pc, msg::LinkUp{l.id});
    Log(fmt::format("link {} {}: '{}' -> '{}' over {}", l.id, services_[l.provider_sid].service.key(),
                    pc->name, cc ? cc->name : "?", ToString(l.transport)));
  }

  // Removes a service and every link it is an end of, telling the other ends.
  void RemoveService(std::uint32_t sid, const std::string& reason) {
    ClientRec* owner = ClientOf(sid);
    const std::string owner_name = owner ? owner->name : "";
    for (auto it = links_.begin(); it != links_.end();) {
      LinkRec& l = it->second;
      if (l.provider_sid == sid || l.consumer_sid == sid) {
        const std::uint32_t other = l.provider_sid == sid ? l.consumer_sid : l.provider_sid;
        if (ClientRec* oc = ClientOf(other)) {
          SendTo(*oc, msg::LinkDown{l.id, owner_name, reason});
        }
        it = links_.erase(it);
      } else {
        ++it;
      }
    }
    for (auto it = refused_.begin(); it != refused_.end();) {
      it = (it->first == sid || it->second == sid) ? refused_.erase(it) : std::next(it);
    }
    services_.erase(sid);
  }

  void DropDead() {
    bool any = false;
    // Loop until stable: telling peers may find more dead connections.
    for (;;) {
      auto it =
          std::find_if(clients_.begin(), clients_.end(), [](auto& kv) { return !kv.second->dead.empty(); });
      if (it == clients_.end()) {
        break;
      }
      any = true;
      ClientRec& c = *it->second;
      const std::string name = c.name;
      const std::string reason = c.dead;
      const bool welcomed = c.welcomed;
      if (welcomed) {
        Log(fmt::format("client '{}' lost: {}", name, reason));
        std::vector<std::uint32_t> sids;
        for (auto& [sid, s] : services_) {
          if (s.client == c.id) {
            sids.push_back(sid);
          }
        }
        for (auto sid : sids) {
          RemoveService(sid, reason);  // peers hear the name while it is still known
        }
      }
      if (!welcomed && reason != "refused") {
        Log(fmt::format("connection dropped before hello: {}", reason));
      }
      clients_.erase(it);
      if (welcomed) {
        for (auto& [id, other] : clients_) {
          if (other->welcomed) {
            SendTo(*other, msg::ClientGone{name, reason});
          }
        }
      }
    }
    if (any) {
      Rematch();
    }
  }

  void SetRunStateLocked(RunState s, const std::string& by) {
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

core::Result<std::unique_ptr<Server>> Server::Start(ServerOptions options) {
  auto where = ParseHostPort(options.listen, kDefaultServerPort);
  if (!where.ok()) {
    return where.error();
  }
  auto impl = std::make_unique<Impl>(std::move(options));
  auto fd = ListenTcp(*where);
  if (!fd.ok()) {
    return fd.error();
  }
  impl->listen_fd_ = std::move(fd).value();
  SetNonBlocking(impl->listen_fd_.get());
  impl->wake_fd_ = UniqueFd(eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
  std::random_device rd;
  impl->link_prefix_ = fmt::format("{}-{:08x}", getpid(), rd());
  std::unique_ptr<Server> s(new Server());
  s->port_ = LocalPort(impl->listen_fd_.get());
  s->host_ = where->host;
  impl->Log(fmt::format("server listening on {}:{}", s->host_, s->port_));
  Impl* raw = impl.get();
  s->impl_ = std::move(impl);
  raw->thread_ = std::thread([raw] { raw->Run(); });
  return s;
}

Server::~Server() {
  if (!impl_) {
    return;
  }
  impl_->stop_ = true;
  std::uint64_t one = 1;
  (void)!write(impl_->wake_fd_.get(), &one, sizeof one);
  impl_->thread_.join();
}

std::string Server::address() const {
  return fmt::format("{}:{}", host_ == "0.0.0.0" ? "127.0.0.1" : host_, port_);
}

void Server::SetRunState(RunState s) {
  std::lock_guard lock(impl_->mu_);
  impl_->SetRunStateLocked(s, "server");
  impl_->DropDead();
}

RunState Server::run_state() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->run_state_;
}

std::vector<std::string> Server::Clients() const {
  std::lock_guard lock(impl_->mu_);
  std::vector<std::string> out;
  for (auto& [id, c] : impl_->clients_) {
    if (c->welcomed) {
      out.push_back(c->name);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<LinkInfo> Server::Links() const {
  std::lock_guard lock(impl_->mu_);
  std::vector<LinkInfo> out;
  for (auto& [id, l] : impl_->links_) {
    LinkInfo i;
    i.link_id = id;
    auto ps = impl_->services_.find(l.provider_sid);
    i.service = ps == impl_->services_.end() ? "" : ps->second.service.key();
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

std::vector<std::string> Server::Log() const {
  std::lock_guard lock(impl_->mu_);
  return impl_->log_;
}

}  // namespace fast::hydra
