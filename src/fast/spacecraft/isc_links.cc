#include "fast/spacecraft/isc_links.h"

#include <fmt/format.h>

namespace fast::spacecraft {

bool IscLinks::Route(Message& m) {
  const isc::Decision d = net_.Route(m.from, m.to, m.seq, m.sent_true, m.size);
  if (d.fate != isc::Fate::kDelivered) return false;
  m.deliver_true = d.deliver;
  return true;
}

isc::LinkStats IscLinks::stats(std::uint32_t from, std::uint32_t to) const {
  const isc::Link* l = net_.Find(from, to);
  return l ? l->stats() : isc::LinkStats{};
}

std::string IscLinks::Report(const std::vector<std::string>& names) const {
  std::string out;
  const auto name = [&](std::uint32_t i) { return i < names.size() ? names[i] : fmt::format("{}", i); };
  for (std::uint32_t a = 0; a < net_.size(); ++a)
    for (std::uint32_t b = 0; b < net_.size(); ++b) {
      const isc::Link* l = net_.Find(a, b);
      if (!l) continue;
      const isc::LinkStats& s = l->stats();
      out += fmt::format(
          "{} -> {}: sent {} delivered {} dropped {} (window {}, random {}, burst {}, size {}, rate {}, "
          "queue {}) late {} held {}",
          name(a), name(b), s.sent, s.delivered, s.dropped(), s.dropped_window, s.dropped_random,
          s.dropped_burst, s.dropped_size, s.dropped_rate, s.dropped_queue, s.late, s.held);
      if (s.delivered > 0)
        out += fmt::format(" latency mean {:.6f} s sd {:.6f} s min {:.6f} s max {:.6f} s", s.latency_mean_s(),
                           s.latency_rms_about_mean_s(), s.latency_min.seconds(), s.latency_max.seconds());
      out += '\n';
    }
  if (net_.unlinked() > 0) out += fmt::format("no link: {} messages\n", net_.unlinked());
  return out;
}

core::Result<std::unique_ptr<BoardPositions>> BoardPositions::Create(RelativeBoard& board,
                                                                     const std::vector<std::string>& nodes) {
  std::unique_ptr<BoardPositions> p(new BoardPositions(board));
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    auto k = board.ResolveNode(static_cast<std::uint32_t>(i), nodes[i]);
    if (!k.ok()) return core::Error{"isc light time: " + k.error().message};
    p->node_.push_back(*k);
  }
  return p;
}

bool BoardPositions::Position(std::uint32_t id, SimTime t, Eigen::Vector3d* p_W) {
  if (id >= node_.size()) return false;
  devices::RemoteNodeState s;
  if (!board_.Query(id, node_[id], t, &s)) return false;
  *p_W = s.T_WN.p;
  return true;
}

}  // namespace fast::spacecraft
