// The ISC link model (fast/isc/link.h) as the executive's LinkModel. IscLinks routes each
// message through the isc::Network link of its (from, to) pair: the delivery time it decides becomes
// Message::deliver_true; a drop (or a pair without a link) returns false. The time tag,
// Message::sent_sclk (the sender's SCLK register, set by the executive), travels untouched.
// MinDelay is the link's smallest possible latency (delay minus the jitter bound, plus the
// light-time lower bound and, with a data rate, the air time of a 1-byte message), so the
// Formation's lookahead window never lets a message arrive in a window already run. Route runs at the sender
// (in lockstep on the exchange thread, in spacecraft order; in real time under the formation's lock), so each
// link sees its messages in sequence order.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "fast/isc/link.h"
#include "fast/spacecraft/formation.h"

namespace fast::spacecraft {

class IscLinks final : public LinkModel {
 public:
  explicit IscLinks(isc::Network network) : net_(std::move(network)) {}

  bool Route(Message& m) override;
  SimTime MinDelay(std::uint32_t from, std::uint32_t to) const override { return net_.MinDelay(from, to); }
  void Save(core::StateWriter& w) const override { net_.Save(w); }
  void Load(core::StateReader& r) override { net_.Load(r); }

  isc::Network& network() { return net_; }
  const isc::Network& network() const { return net_; }
  // Statistics of the link from -> to (zeros if there is none).
  isc::LinkStats stats(std::uint32_t from, std::uint32_t to) const;
  // One line per link: "sc0 -> sc1: sent 1000 delivered 897 dropped 103 (window 0, random 98, ...)".
  std::string Report(const std::vector<std::string>& names) const;

  // The links of a scenario: `spec` is a scenario::FormationSpec (its `isc`, `spacecraft` names and
  // `seed`). A template because the scenario layer comes after this one (DESIGN.md section 6); the
  // caller includes fast/scenario/scenario.h. "all" on either side expands to every other
  // spacecraft (IscLinkSpec::Covers). `positions` serves light time and is required when a link
  // asks for it.
  template <typename FormationSpec>
  static core::Result<std::unique_ptr<IscLinks>> FromScenario(const FormationSpec& spec,
                                                              isc::PositionSource* positions = nullptr);
  // One scenario link in the units of the isc model (ms -> ns, windows in s, jitter a Gaussian
  // 1 sigma truncated at 4 sigma, the data rate in whole bits per second).
  template <typename IscLinkSpec>
  static isc::LinkParams ToLinkParams(const IscLinkSpec& l);

 private:
  isc::Network net_;
};

// Light-time positions from the formation's RelativeBoard: the inertial position of one node per
// spacecraft, as published at the last exchange and extrapolated linearly to the send time (over
// at most one window: at 1 mm/s^2 and 100 ms that is 5 um, 2e-14 s of light time). Deterministic in
// lockstep: exchanges run on one thread in spacecraft order.
class BoardPositions final : public isc::PositionSource {
 public:
  // `nodes[i]` is the node of spacecraft i whose position counts (resolved on the board now).
  static core::Result<std::unique_ptr<BoardPositions>> Create(RelativeBoard& board,
                                                              const std::vector<std::string>& nodes);
  bool Position(std::uint32_t id, SimTime t, Eigen::Vector3d* p_W) override;

 private:
  explicit BoardPositions(RelativeBoard& board) : board_(board) {}
  RelativeBoard& board_;
  std::vector<int> node_;
};

// ---- templates ----

template <typename IscLinkSpec>
isc::LinkParams IscLinks::ToLinkParams(const IscLinkSpec& l) {
  isc::LinkParams p;
  p.delay = SimTime::FromSeconds(l.delay_ms * 1e-3);
  p.jitter_shape = isc::JitterShape::kGaussian;
  p.jitter = SimTime::FromSeconds(l.jitter_ms * 1e-3);
  p.light_time = l.light_time;
  for (const auto& w : l.dropouts)
    p.dropouts.push_back({SimTime::FromSeconds(w.from_s), SimTime::FromSeconds(w.to_s)});
  for (const auto& b : l.delay_bursts)
    p.delay_bursts.push_back({SimTime::FromSeconds(b.from_s), SimTime::FromSeconds(b.to_s),
                              SimTime::FromSeconds(b.extra_ms * 1e-3)});
  p.drop_probability = l.drop_probability;
  p.gilbert_elliott = {.p_good_bad = l.gilbert_elliott.p_good_bad,
                       .p_bad_good = l.gilbert_elliott.p_bad_good,
                       .loss_good = l.gilbert_elliott.loss_good,
                       .loss_bad = l.gilbert_elliott.loss_bad};
  p.max_bytes = l.max_bytes;
  p.max_rate_hz = l.max_rate_hz;
  p.data_rate_bps = static_cast<std::int64_t>(l.data_rate_bps);  // a whole number (the scenario checks)
  p.frame_overhead_bytes = l.frame_overhead_bytes;
  p.queue_bytes = l.queue_bytes;
  return p;
}

template <typename FormationSpec>
core::Result<std::unique_ptr<IscLinks>> IscLinks::FromScenario(const FormationSpec& spec,
                                                               isc::PositionSource* positions) {
  const auto n = static_cast<std::uint32_t>(spec.spacecraft.size());
  isc::Network net(n, spec.seed);
  net.set_positions(positions);
  for (std::size_t k = 0; k < spec.isc.size(); ++k) {
    const auto& l = spec.isc[k];
    const isc::LinkParams p = ToLinkParams(l);
    for (std::uint32_t a = 0; a < n; ++a)
      for (std::uint32_t b = 0; b < n; ++b) {
        const std::string& an = spec.spacecraft[a].name;
        const std::string& bn = spec.spacecraft[b].name;
        if (!l.Covers(an, bn)) continue;
        const std::string at = "isc[" + std::to_string(k) + "] " + an + " -> " + bn + ": ";
        if (p.light_time && !positions) return core::Error{at + "light_time needs spacecraft positions"};
        auto s = net.Add(a, b, p);
        if (!s.ok()) return core::Error{at + s.message()};
      }
  }
  return std::make_unique<IscLinks>(std::move(net));
}

}  // namespace fast::spacecraft
