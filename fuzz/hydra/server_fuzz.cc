// libFuzzer target for the HYDRA server's whole message handling (ServerCore: framing, hello and
// token, declarations and matching, link set-up, run control, leases, PPS, drops), without
// sockets. The input is a program of operations on a few connections: raw bytes (any stream at
// all), well-formed messages built from the input's bytes (so deep states are reached), time
// steps, closes and partial reads of the output. Properties checked after every operation:
// nothing crashes or reads out of bounds (ASan/UBSan); what the server sends each connection is a
// stream of valid control packets; no connection's buffered input or queued output exceeds its
// bound; every link names a provider and a consumer that are connected clients.
#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fast/hydra/control.h"
#include "fast/hydra/server.h"

namespace fast::hydra {
// The fuzzer links no connector (they pull in shared memory and DDS); transport and delivery names
// only appear in log lines here.
std::string_view ToString(Transport) {
  return "transport";
}
std::string_view ToString(Delivery) {
  return "delivery";
}
}  // namespace fast::hydra

namespace {

using namespace fast::hydra;

void Require(bool cond) {
  if (!cond) __builtin_trap();
}

constexpr const char* kToken = "fuzz-token";

class Input {
 public:
  Input(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  bool more() const { return i_ < n_; }
  std::uint8_t byte() { return i_ < n_ ? d_[i_++] : 0; }
  std::span<const std::byte> bytes(std::size_t n) {
    n = std::min(n, n_ - i_);
    auto s = std::span<const std::byte>(reinterpret_cast<const std::byte*>(d_ + i_), n);
    i_ += n;
    return s;
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t i_ = 0;
};

Service MakeService(Input& in) {
  const std::uint8_t a = in.byte(), b = in.byte();
  Service s;
  s.name = std::string(1, static_cast<char>('a' + a % 4));
  s.spacecraft = (a >> 2) % 3;
  s.type = DataType{(b & 1) ? "T" : "U", 1u + ((b >> 1) & 1u), 7};
  s.role = (a & 0x20) ? Role::kConsumer : Role::kProvider;
  s.transport = static_cast<Transport>((b >> 2) % 5);  // 4 is invalid
  s.max_payload = (b & 0x40) ? 0 : 64;                 // 0 is invalid
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  ServerOptions o;
  o.token = kToken;
  o.pps_period_ns = (in.byte() & 1) ? 5'000'000 : 0;
  o.max_clients = 4;
  o.max_services_per_client = 6;
  o.max_frame_bytes = 4096;
  o.max_input_buffer_bytes = 8192;
  o.max_input_burst_bytes = 16384;
  o.max_input_bytes_per_s = 65536;
  o.max_output_queue_bytes = 4096;
  o.log_lines = 16;
  ServerCore core(o);
  std::int64_t now = 1'000'000'000;
  std::vector<std::uint32_t> conns;
  std::map<std::uint32_t, std::uint64_t> seq;
  std::map<std::uint32_t, FrameAssembler> heard;  // what each connection was sent, re-framed
  auto pick = [&](std::uint8_t b) -> std::uint32_t { return conns.empty() ? 0 : conns[b % conns.size()]; };
  auto send = [&](std::uint32_t c, const auto& m) {
    const auto bytes = EncodeControl(m, ++seq[c]);
    core.Receive(c, std::span(bytes).first(std::min(bytes.size(), core.Room(c))), now);
  };
  auto drain = [&](std::uint32_t c, std::size_t limit) {
    auto out = core.Output(c);
    const std::size_t n = std::min(out.size(), limit);
    heard[c].Append(out.first(n));
    core.Sent(c, n);
    for (;;) {
      auto next = heard[c].Next();
      Require(next.ok());  // the server only ever sends valid packets
      if (!next->has_value()) break;
      Require((*next)->header.type_id >= msg::kHello && (*next)->header.type_id <= msg::kBye);
    }
  };
  for (int k = 0; k < 2; ++k) conns.push_back(core.Open(now));
  while (in.more()) {
    const std::uint8_t op = in.byte();
    const std::uint32_t c = pick(in.byte());
    switch (op % 12) {
      case 0: {  // raw bytes: any stream whatsoever
        const std::size_t n = std::min<std::size_t>(in.byte() * 8u, core.Room(c));
        core.Receive(c, in.bytes(n), now);
        break;
      }
      case 1: {  // hello: right, wrong or no token
        msg::Hello h;
        const std::uint8_t b = in.byte();
        h.name = std::string(1, static_cast<char>('p' + b % 5));
        h.lease_ns = (b & 0x80) ? 20'000'000 : 1'000'000'000;
        h.token = (b & 0x20) ? kToken : (b & 0x40) ? "wrong" : "";
        h.pid = b & 1;
        h.host_id = (b & 2) ? "h1" : "h2";
        send(c, h);
        break;
      }
      case 2:
        send(c, msg::Declare{in.byte(), MakeService(in)});
        break;
      case 3:
        send(c, msg::Withdraw{in.byte() % 16u});
        break;
      case 4: {
        msg::WriterReady r;
        r.link_id = in.byte() % 16u;
        if (in.byte() & 1) r.error = "no";
        send(c, r);
        break;
      }
      case 5: {
        msg::ReaderReady r;
        r.link_id = in.byte() % 16u;
        if (in.byte() & 1) r.error = "no";
        send(c, r);
        break;
      }
      case 6:
        send(c, msg::RunControlRequest{static_cast<RunState>(in.byte() % 4)});
        break;
      case 7:
        now += std::int64_t{in.byte()} * 1'000'000;
        core.Tick(now);
        break;
      case 8:
        core.Closed(c, "closed");
        break;
      case 9:
        drain(c, std::size_t{in.byte()} * 64u);
        break;
      case 10:
        conns.push_back(core.Open(now));
        break;
      case 11:
        if (in.byte() & 1) {
          send(c, msg::Bye{});
        } else {
          core.SetRunState(static_cast<RunState>(in.byte() % 3), "server");
        }
        break;
    }
    for (auto& closing : core.TakeClosing()) {
      std::erase(conns, closing.conn);
      heard[closing.conn].Append(closing.last_words);
      for (;;) {
        auto next = heard[closing.conn].Next();
        Require(next.ok());
        if (!next->has_value()) break;
      }
      heard.erase(closing.conn);
    }
    const ServerStats st = core.stats();
    Require(st.input_high_water <= o.max_input_buffer_bytes);
    Require(st.output_high_water <= o.max_output_queue_bytes);
    Require(core.Log().size() <= o.log_lines);
    const auto clients = core.Clients();
    const std::set<std::string> names(clients.begin(), clients.end());
    for (const LinkInfo& l : core.Links()) {
      Require(names.count(l.provider) == 1 && names.count(l.consumer) == 1 && !l.service.empty());
    }
    Require(st.links == core.Links().size());
  }
  return 0;
}
