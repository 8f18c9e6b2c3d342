#include "fast/hydra/demo.h"

#include <fmt/format.h>

#include <mutex>
#include <ostream>
#include <thread>

#include "fast/hydra/net.h"

namespace fast::hydra {
namespace {

std::string_view KindName(PeerEvent::Kind k) {
  switch (k) {
    case PeerEvent::Kind::kAppeared:
      return "appeared";
    case PeerEvent::Kind::kLost:
      return "lost";
    case PeerEvent::Kind::kRefused:
      return "refused";
    case PeerEvent::Kind::kClientGone:
      return "gone";
  }
  return "?";
}

class Printer {
 public:
  explicit Printer(std::ostream& out) : out_(out) {}
  void Line(const std::string& s) {
    std::lock_guard lock(mu_);
    out_ << s << '\n';
    out_.flush();
  }
  void Event(const PeerEvent& e) {
    Line(fmt::format("event {} {} {} {} {} {} {}", e.mono_ns, KindName(e.kind),
                     e.service.empty() ? "-" : e.service, e.peer.empty() ? "-" : e.peer,
                     ToString(e.transport), e.source.empty() ? "-" : e.source, e.message));
  }

 private:
  std::mutex mu_;
  std::ostream& out_;
};

Service DemoService(const DemoOptions& o) {
  Service s;
  s.name = o.service;
  s.spacecraft = o.spacecraft;
  s.type = TypeOf<DemoSample>();
  s.type.version = o.type_version;
  s.period_ns = o.rate_hz > 0 ? static_cast<std::int64_t>(1e9 / o.rate_hz) : 0;
  s.transport = o.transport;
  s.max_payload = 256;
  s.lease_ns = o.lease_ns;
  return s;
}

core::Result<std::unique_ptr<Client>> Connect(const DemoOptions& o, Printer& p) {
  ClientOptions co;
  co.name = o.name;
  co.server = o.server;
  co.lease_ns = o.lease_ns;
  auto c = Client::Connect(co);
  if (!c.ok()) {
    return c;
  }
  c.value()->OnPeer([&p](const PeerEvent& e) { p.Event(e); });
  c.value()->OnRunControl([&p](RunState s, const std::string& by) {
    p.Line(fmt::format("run {} {} {}", MonotonicNs(), ToString(s), by));
  });
  c.value()->OnPps(
      [&p](std::uint64_t count, std::int64_t) { p.Line(fmt::format("pps {} {}", MonotonicNs(), count)); });
  return c;
}

}  // namespace

int RunServer(const ServerOptions& options, const std::atomic<bool>& stop, std::ostream& out) {
  Printer p(out);
  ServerOptions o = options;
  o.log = [&p](const std::string& line) { p.Line(fmt::format("{} {}", MonotonicNs(), line)); };
  auto s = Server::Start(o);
  if (!s.ok()) {
    p.Line("error " + s.error().message);
    return 1;
  }
  p.Line("ready");
  while (!stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return 0;
}

int RunDemoProvider(const DemoOptions& o, const std::atomic<bool>& stop, std::ostream& out) {
  Printer p(out);
  auto c = Connect(o, p);
  if (!c.ok()) {
    p.Line("error " + c.error().message);
    return 1;
  }
  auto pub = c.value()->Provide(DemoService(o));
  if (!pub.ok()) {
    p.Line("error " + pub.error().message);
    return 1;
  }
  p.Line("ready");
  const std::int64_t period = o.rate_hz > 0 ? static_cast<std::int64_t>(1e9 / o.rate_hz) : 1'000'000;
  std::int64_t next = MonotonicNs();
  for (std::uint64_t k = 0; !stop.load() && (o.count == 0 || k < o.count);) {
    if (pub.value()->consumer_count() > 0) {
      DemoSample s;
      s.spacecraft = o.spacecraft;
      s.k = k;
      s.sent_mono_ns = MonotonicNs();
      s.value = {static_cast<double>(k), -static_cast<double>(k), static_cast<double>(o.spacecraft)};
      if (auto st = pub.value()->PublishValue(s, PublishTags{s.sent_mono_ns, s.sent_mono_ns}); !st.ok()) {
        p.Line("error " + st.message());
      }
      ++k;
    }
    next += period;
    const std::int64_t wait = next - MonotonicNs();
    if (wait > 0) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
    }
  }
  return 0;
}

int RunDemoConsumer(const DemoOptions& o, const std::atomic<bool>& stop, std::ostream& out) {
  Printer p(out);
  auto c = Connect(o, p);
  if (!c.ok()) {
    p.Line("error " + c.error().message);
    return 1;
  }
  std::atomic<std::uint64_t> received{0};
  auto sub = c.value()->Consume(DemoService(o), WaitMode::kBlocking, [&](const Message& m) {
    DemoSample s;
    const bool ok = DecodeTyped(PacketView{m.header, m.payload}, s).ok() && s.spacecraft == o.spacecraft &&
                    s.value[0] == static_cast<double>(s.k) && s.value[1] == -static_cast<double>(s.k) &&
                    s.value[2] == static_cast<double>(o.spacecraft) && m.header.sequence == s.k;
    if (o.print_data) {
      p.Line(fmt::format("data {} {} {} {} {}", m.received_mono_ns, m.header.sequence, s.k, s.spacecraft,
                         ok ? 1 : 0));
    }
    ++received;
  });
  if (!sub.ok()) {
    p.Line("error " + sub.error().message);
    return 1;
  }
  p.Line("ready");
  while (!stop.load() && (o.count == 0 || received.load() < o.count)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return 0;
}

namespace {
LinkSpec RawDdsSpec(const std::string& link) {
  LinkSpec spec;
  spec.name = link;
  spec.max_message_bytes = 512;
  return spec;
}
}  // namespace

int RunDdsWriter(const std::string& link, const std::atomic<bool>& stop, std::ostream& out) {
  Printer p(out);
  auto c = GetConnector(Transport::kDds);
  auto w = c.value()->OpenWriter(RawDdsSpec(link));
  if (!w.ok()) {
    p.Line("error " + w.error().message);
    return 1;
  }
  if (auto st = w.value()->WaitForReader(30'000'000'000); !st.ok()) {
    p.Line("error " + st.message());
    return 1;
  }
  p.Line("ready");
  for (std::uint64_t k = 0; !stop.load(); ++k) {
    std::vector<std::byte> pkt;
    PacketHeader h;
    h.type_id = DemoSample::kTypeId;
    h.sequence = k;
    (void)EncodePacket(h, {}, pkt);
    (void)w.value()->Send(pkt);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return 0;
}

int RunDdsReader(const std::string& link, const std::atomic<bool>& stop, std::ostream& out) {
  Printer p(out);
  auto c = GetConnector(Transport::kDds);
  auto r = c.value()->OpenReader(RawDdsSpec(link), WaitMode::kBlocking);
  if (!r.ok()) {
    p.Line("error " + r.error().message);
    return 1;
  }
  p.Line("ready");
  std::vector<std::byte> buf(512);
  bool lost = false;
  while (!stop.load()) {
    auto n = r.value()->Receive(buf, 5'000'000);
    if (n.ok() && *n > 0) {
      Decoded d = DecodePacket(std::span(buf).first(*n));
      p.Line(fmt::format("data {} {} 0 0 {}", MonotonicNs(), d.ok() ? d.packet.header.sequence : 0,
                         d.ok() ? 1 : 0));
    }
    if (!lost && !r.value()->WriterAlive()) {
      lost = true;
      p.Line(fmt::format("writer-lost {}", MonotonicNs()));
    }
  }
  return 0;
}

}  // namespace fast::hydra
