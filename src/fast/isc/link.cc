#include "fast/isc/link.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "fast/devices/random.h"

namespace fast::isc {

namespace {

// High half of the Philox block word: keeps link streams apart from device streams of the same run
// seed (devices use small block indices there; devices/random.h).
constexpr std::uint32_t kStreamTag = 0x15C00000u;
// Stream blocks of one message: 0 loss and chain, 1 burst loss and uniform jitter, 2.. Gaussian.
constexpr std::uint32_t kFirstNormalBlock = 2;
constexpr int kNormalBlocks = 32;  // 64 candidates; every one is rejected with p < 2^-64
constexpr std::int64_t kMaxDataRateBps = 1'000'000'000'000;
constexpr int kMaxFrameOverhead = 65536;
constexpr std::size_t kFirstQueueRing = 256;  // entries; the ring doubles beyond
constexpr double kMaxAirTimeS = 1e6;          // of a max_bytes message: keeps the ns arithmetic in range

__extension__ typedef __int128 i128;  // exact products of bits and 1e9 ns

// Bits on the air for a message of `bytes` (a frame carries at least one byte).
std::int64_t AirBits(std::int64_t bytes, int overhead) {
  return 8 * (std::max<std::int64_t>(bytes, 1) + overhead);
}

bool Probability(double p) {
  return p >= 0 && p <= 1;  // false for NaN
}

}  // namespace

double GilbertElliott::StationaryBad() const {
  const double s = p_good_bad + p_bad_good;
  return s > 0 ? p_good_bad / s : 0.0;
}

double GilbertElliott::StationaryLoss() const {
  const double b = StationaryBad();
  return b * loss_bad + (1 - b) * loss_good;
}

SimTime LinkParams::JitterBound() const {
  if (jitter_shape == JitterShape::kUniform) return jitter;
  return SimTime{
      static_cast<std::int64_t>(std::floor(static_cast<double>(jitter.ns) * jitter_truncation_sigma))};
}

double LinkStats::latency_mean_s() const {
  return delivered > 0 ? latency_sum_ns / static_cast<double>(delivered) * 1e-9 : 0.0;
}

double LinkStats::latency_rms_about_mean_s() const {
  if (delivered == 0) return 0.0;
  const double n = static_cast<double>(delivered);
  const double m = latency_sum_ns / n;
  return std::sqrt(std::max(0.0, latency_sum_sq_ns2 / n - m * m)) * 1e-9;
}

void LinkStats::Add(const LinkStats& o) {
  sent += o.sent;
  delivered += o.delivered;
  dropped_window += o.dropped_window;
  dropped_random += o.dropped_random;
  dropped_burst += o.dropped_burst;
  dropped_size += o.dropped_size;
  dropped_rate += o.dropped_rate;
  dropped_queue += o.dropped_queue;
  late += o.late;
  held += o.held;
  light_time_unknown += o.light_time_unknown;
  latency_min = std::min(latency_min, o.latency_min);
  latency_max = std::max(latency_max, o.latency_max);
  latency_sum_ns += o.latency_sum_ns;
  latency_sum_sq_ns2 += o.latency_sum_sq_ns2;
}

// ---- Link ----

core::Status LinkParams::Check() const {
  auto bad = [](std::string key, const std::string& what) {
    return core::Error{fmt::format("{} {}", key, what), key};
  };
  if (delay.ns < 0) return bad("delay", fmt::format("must be >= 0 (got {} ns)", delay.ns));
  if (jitter.ns < 0) return bad("jitter", fmt::format("must be >= 0 (got {} ns)", jitter.ns));
  if (!(jitter_truncation_sigma > 0 && jitter_truncation_sigma <= 10))
    return bad("jitter_truncation_sigma",
               fmt::format("must be in (0, 10] (got {})", jitter_truncation_sigma));
  if (!(min_range_m >= 0 && std::isfinite(min_range_m)))
    return bad("min_range_m", fmt::format("must be >= 0 (got {})", min_range_m));
  for (std::size_t i = 0; i < dropouts.size(); ++i)
    if (dropouts[i].to < dropouts[i].from)
      return bad(fmt::format("dropouts[{}]", i), fmt::format("ends before it starts ({} ns < {} ns)",
                                                             dropouts[i].to.ns, dropouts[i].from.ns));
  for (std::size_t i = 0; i < delay_bursts.size(); ++i) {
    const DelayBurst& b = delay_bursts[i];
    if (b.to < b.from)
      return bad(fmt::format("delay_bursts[{}]", i),
                 fmt::format("ends before it starts ({} ns < {} ns)", b.to.ns, b.from.ns));
    if (b.extra.ns < 0)
      return core::Error{fmt::format("delay_bursts[{}]: extra must be >= 0 (got {} ns)", i, b.extra.ns),
                         fmt::format("delay_bursts[{}].extra", i)};
  }
  const auto& ge = gilbert_elliott;
  for (auto [name, v] : {std::pair{"drop_probability", drop_probability},
                         std::pair{"gilbert_elliott.p_good_bad", ge.p_good_bad},
                         std::pair{"gilbert_elliott.p_bad_good", ge.p_bad_good},
                         std::pair{"gilbert_elliott.loss_good", ge.loss_good},
                         std::pair{"gilbert_elliott.loss_bad", ge.loss_bad}})
    if (!Probability(v)) return bad(name, fmt::format("must be in [0, 1] (got {})", v));
  if (max_bytes < 1) return bad("max_bytes", fmt::format("must be >= 1 (got {})", max_bytes));
  if (!(max_rate_hz >= 0 && max_rate_hz <= 1e5))
    return bad("max_rate_hz", fmt::format("must be in [0, 1e5] (got {})", max_rate_hz));
  if (late_after.ns < 0) return bad("late_after", fmt::format("must be >= 0 (got {} ns)", late_after.ns));
  if (data_rate_bps < 0 || data_rate_bps > kMaxDataRateBps)
    return bad("data_rate_bps", fmt::format("must be in [0, 1e12] (got {})", data_rate_bps));
  if (frame_overhead_bytes < 0 || frame_overhead_bytes > kMaxFrameOverhead)
    return bad("frame_overhead_bytes",
               fmt::format("must be in [0, {}] (got {})", kMaxFrameOverhead, frame_overhead_bytes));
  if (queue_bytes < 0) return bad("queue_bytes", fmt::format("must be >= 0 (got {})", queue_bytes));
  if (data_rate_bps == 0 && (frame_overhead_bytes > 0 || queue_bytes > 0))
    return bad(frame_overhead_bytes > 0 ? "frame_overhead_bytes" : "queue_bytes",
               "needs a data_rate_bps (without one nothing is on the air or waits)");
  if (data_rate_bps > 0) {
    const double air_s =
        static_cast<double>(AirBits(max_bytes, frame_overhead_bytes)) / static_cast<double>(data_rate_bps);
    if (air_s > kMaxAirTimeS)
      return bad("data_rate_bps",
                 fmt::format("{} is too low: a message of max_bytes ({}) would be on the air "
                             "for {:.3g} s (at most 1e6 s)",
                             data_rate_bps, max_bytes, air_s));
  }
  return {};
}

core::Result<Link> Link::Create(const LinkParams& p, const LinkKey& key) {
  const std::string at = fmt::format("isc link {} -> {}", key.from, key.to);
  if (key.from >= 65536 || key.to >= 65536) return core::Error{at + ": spacecraft ids must be below 65536"};
  if (key.from == key.to) return core::Error{at + ": a link joins two different spacecraft"};
  if (auto s = p.Check(); !s.ok()) return core::Error{fmt::format("{}: {}", at, s.message()), s.error().key};
  return Link(p, key);
}

Link::Link(const LinkParams& p, const LinkKey& key) : p_(p), key_(key) {
  word3_ = (key.from << 16) | key.to;
  bound_ns_ = p_.JitterBound().ns;
  lower_ns_ = std::min(bound_ns_, p_.delay.ns);
  if (p_.max_rate_hz > 0) {
    rate_k_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(p_.max_rate_hz)));
    rate_w_ = SimTime{std::llround(static_cast<double>(rate_k_) * 1e9 / p_.max_rate_hz)};
    s_.recent.assign(static_cast<std::size_t>(rate_k_), SimTime{});
  }
  if (p_.queue_bytes > 0)
    s_.queue.resize(std::min(static_cast<std::size_t>(p_.queue_bytes), kFirstQueueRing));
}

void Link::set_state(const LinkState& s) {
  FAST_CHECK(s.recent.size() == s_.recent.size(), "isc: link state from a link with another rate limit");
  s_ = s;
}

static_assert(sizeof(LinkStats) == 15 * 8, "link stats go to checkpoints as their bytes: no padding");
static_assert(sizeof(Queued) == 16, "queued messages go to checkpoints as their bytes: no padding");

void Link::Save(core::StateWriter& w) const {
  w.Tag("LINK", fmt::format("{}->{}", key_.from, key_.to));
  w.Put<std::uint8_t>(s_.bad ? 1 : 0);
  w.Put<std::uint8_t>(s_.any ? 1 : 0);
  w.Put(s_.last_seq);
  w.Put(s_.last_deliver);
  w.PutVector(s_.recent);
  w.Put<std::uint64_t>(s_.recent_next);
  w.Put<std::uint64_t>(s_.recent_count);
  w.Put(s_.tx_free);
  w.Put(s_.tx_free_rem);
  std::vector<Queued> queue(s_.queue_count);  // oldest first
  for (std::size_t i = 0; i < s_.queue_count; ++i) queue[i] = s_.queue[(s_.queue_head + i) % s_.queue.size()];
  w.PutVector(queue);
  w.Put(s_.stats);
}

void Link::Load(core::StateReader& r) {
  const std::string name = fmt::format("{}->{}", key_.from, key_.to);
  if (!r.Expect("LINK", name)) return;
  s_.bad = r.Get<std::uint8_t>() != 0;
  s_.any = r.Get<std::uint8_t>() != 0;
  r.Get(s_.last_seq);
  r.Get(s_.last_deliver);
  r.GetSpan(std::span<SimTime>(s_.recent), fmt::format("isc link {}: rate limiter", name));
  const auto next = r.Get<std::uint64_t>(), count = r.Get<std::uint64_t>();
  const auto tx_free = r.Get<SimTime>();
  const auto tx_free_rem = r.Get<std::int64_t>();
  std::vector<Queued> queue;
  r.GetVector(queue);
  r.Get(s_.stats);
  if (!r.ok()) return;
  if (count > s_.recent.size() || (s_.recent.empty() ? next != 0 : next >= s_.recent.size()))
    return r.Fail(fmt::format("isc link {}: rate limiter at {} of {} in a ring of {}", name, next, count,
                              s_.recent.size()));
  if (tx_free_rem < 0 || (tx_free_rem > 0 && tx_free_rem >= p_.data_rate_bps))
    return r.Fail(fmt::format("isc link {}: transmitter remainder {} out of [0, {})", name, tx_free_rem,
                              p_.data_rate_bps));
  std::int64_t bytes = 0;
  for (std::size_t i = 0; i < queue.size(); ++i) {
    if (queue[i].bytes < 1 || (i > 0 && queue[i].end < queue[i - 1].end))
      return r.Fail(fmt::format("isc link {}: transmit queue entry {} is not a message in order", name, i));
    bytes += queue[i].bytes;
  }
  if (!queue.empty() && bytes > p_.queue_bytes)
    return r.Fail(fmt::format("isc link {}: a transmit queue of {} bytes where the link holds at most {}",
                              name, bytes, p_.queue_bytes));
  s_.recent_next = static_cast<std::size_t>(next);
  s_.recent_count = static_cast<std::size_t>(count);
  s_.tx_free = tx_free;
  s_.tx_free_rem = tx_free_rem;
  s_.queue_head = 0;
  s_.queue_count = queue.size();
  s_.queued_bytes = bytes;
  if (queue.size() < s_.queue.size()) queue.resize(s_.queue.size());
  s_.queue = std::move(queue);
}

SimTime Link::MinDelay() const {
  SimTime d{p_.delay.ns - lower_ns_};
  if (p_.light_time)
    d += SimTime{static_cast<std::int64_t>(std::floor(p_.min_range_m / kSpeedOfLight_m_s * 1e9))};
  return d + AirTime(1);
}

SimTime Link::AirTime(std::int64_t bytes) const {
  if (p_.data_rate_bps == 0) return {};
  const i128 n = static_cast<i128>(AirBits(bytes, p_.frame_overhead_bytes)) * 1'000'000'000;
  return SimTime{static_cast<std::int64_t>((n + p_.data_rate_bps - 1) / p_.data_rate_bps)};
}

std::array<double, 2> Link::Uniforms(std::uint64_t seq, std::uint32_t block) const {
  const devices::Philox4x32 r = devices::Philox4x32_10(
      {kStreamTag | block, static_cast<std::uint32_t>(seq), static_cast<std::uint32_t>(seq >> 32), word3_},
      {static_cast<std::uint32_t>(key_.run_seed), static_cast<std::uint32_t>(key_.run_seed >> 32)});
  return {devices::UniformFrom64((static_cast<std::uint64_t>(r[0]) << 32) | r[1]),
          devices::UniformFrom64((static_cast<std::uint64_t>(r[2]) << 32) | r[3])};
}

std::array<double, 2> Link::Normals(std::uint64_t seq, std::uint32_t block) const {
  const auto u = Uniforms(seq, block);
  const double radius = std::sqrt(-2.0 * std::log(1.0 - u[0]));  // 1 - u in (0, 1]
  const double angle = 2.0 * std::numbers::pi * u[1];
  return {radius * std::cos(angle), radius * std::sin(angle)};
}

SimTime Link::DrawJitter(std::uint64_t seq) const {
  if (p_.jitter.ns == 0) return {};
  if (p_.jitter_shape == JitterShape::kUniform) {
    // An integer uniform on [-lower, bound].
    const double n = static_cast<double>(bound_ns_ + lower_ns_ + 1);
    const auto k = static_cast<std::int64_t>(std::floor(Uniforms(seq, 1)[1] * n));
    return SimTime{std::min(bound_ns_, k - lower_ns_)};
  }
  const double sigma = static_cast<double>(p_.jitter.ns);
  for (int b = 0; b < kNormalBlocks; ++b) {
    for (double z : Normals(seq, kFirstNormalBlock + static_cast<std::uint32_t>(b))) {
      const std::int64_t j = std::llround(sigma * z);
      if (j >= -lower_ns_ && j <= bound_ns_) return SimTime{j};
    }
  }
  return {};
}

bool Link::RateAllows(SimTime sent) const {
  if (rate_k_ == 0 || s_.recent_count < static_cast<std::size_t>(rate_k_)) return true;
  return sent - s_.recent[s_.recent_next] >= rate_w_;  // the oldest of the last K left the window
}

void Link::RateAccept(SimTime sent) {
  if (rate_k_ == 0) return;
  s_.recent[s_.recent_next] = sent;
  s_.recent_next = (s_.recent_next + 1) % static_cast<std::size_t>(rate_k_);
  s_.recent_count = std::min(s_.recent_count + 1, static_cast<std::size_t>(rate_k_));
}

bool Link::QueueAllows(SimTime sent, std::int64_t bytes) {
  if (p_.queue_bytes == 0) return true;
  // Messages whose transmission has ended by the send leave the queue.
  while (s_.queue_count > 0 && s_.queue[s_.queue_head].end <= sent) {
    s_.queued_bytes -= s_.queue[s_.queue_head].bytes;
    s_.queue_head = (s_.queue_head + 1) % s_.queue.size();
    --s_.queue_count;
  }
  return s_.queued_bytes + std::max<std::int64_t>(bytes, 1) <= p_.queue_bytes;
}

SimTime Link::Transmit(SimTime sent, std::int64_t bytes) {
  if (p_.data_rate_bps == 0) return sent;
  // Idle at the send (free at or before it): the transmission starts there, on a whole ns.
  if (sent > s_.tx_free || (sent == s_.tx_free && s_.tx_free_rem == 0)) {
    s_.tx_free = sent;
    s_.tx_free_rem = 0;
  }
  const i128 n = static_cast<i128>(s_.tx_free_rem) +
                 static_cast<i128>(AirBits(bytes, p_.frame_overhead_bytes)) * 1'000'000'000;
  s_.tx_free += SimTime{static_cast<std::int64_t>(n / p_.data_rate_bps)};
  s_.tx_free_rem = static_cast<std::int64_t>(n % p_.data_rate_bps);
  const SimTime end = s_.tx_free + SimTime{s_.tx_free_rem > 0 ? 1 : 0};
  if (p_.queue_bytes > 0) {
    if (s_.queue_count == s_.queue.size()) {  // full ring: double it, oldest first
      std::vector<Queued> grown(2 * s_.queue.size());
      for (std::size_t i = 0; i < s_.queue_count; ++i)
        grown[i] = s_.queue[(s_.queue_head + i) % s_.queue.size()];
      s_.queue = std::move(grown);
      s_.queue_head = 0;
    }
    const std::int64_t b = std::max<std::int64_t>(bytes, 1);
    s_.queue[(s_.queue_head + s_.queue_count) % s_.queue.size()] = {end, b};
    ++s_.queue_count;
    s_.queued_bytes += b;
  }
  return end;
}

bool Link::InWindow(SimTime sent) const {
  for (const Window& w : p_.dropouts)
    if (sent >= w.from && sent < w.to) return true;
  return false;
}

SimTime Link::BurstDelay(SimTime sent) const {
  SimTime extra{};
  for (const DelayBurst& b : p_.delay_bursts)
    if (sent >= b.from && sent < b.to) extra = extra + b.extra;
  return extra;
}

Decision Link::Route(std::uint64_t seq, SimTime sent, std::size_t bytes, PositionSource* positions) {
  FAST_CHECK(!s_.any || seq > s_.last_seq, "isc: messages on a link must be presented in sequence order");
  s_.any = true;
  s_.last_seq = seq;
  LinkStats& st = s_.stats;
  ++st.sent;
  Decision d;
  // The chain moves once per message presented, whatever becomes of the message.
  const auto u0 = Uniforms(seq, 0);  // [0] independent loss, [1] chain transition
  const GilbertElliott& ge = p_.gilbert_elliott;
  s_.bad = s_.bad ? !(u0[1] < ge.p_bad_good) : u0[1] < ge.p_good_bad;
  d.bad = s_.bad;
  auto drop = [&](Fate f, std::int64_t& counter) {
    d.fate = f;
    ++counter;
    return d;
  };
  if (bytes > static_cast<std::size_t>(p_.max_bytes)) return drop(Fate::kSize, st.dropped_size);
  if (!RateAllows(sent)) return drop(Fate::kRate, st.dropped_rate);
  const auto message_bytes = static_cast<std::int64_t>(bytes);
  if (!QueueAllows(sent, message_bytes)) return drop(Fate::kQueue, st.dropped_queue);
  RateAccept(sent);
  d.transmitted = Transmit(sent, message_bytes);  // on the air whether or not it arrives
  if (InWindow(sent)) return drop(Fate::kWindow, st.dropped_window);
  if (u0[0] < p_.drop_probability) return drop(Fate::kRandom, st.dropped_random);
  if (Uniforms(seq, 1)[0] < (s_.bad ? ge.loss_bad : ge.loss_good))
    return drop(Fate::kBurst, st.dropped_burst);

  const SimTime lt_min{static_cast<std::int64_t>(std::floor(p_.min_range_m / kSpeedOfLight_m_s * 1e9))};
  if (p_.light_time) {
    Eigen::Vector3d a, b;
    if (positions && positions->Position(key_.from, sent, &a) && positions->Position(key_.to, sent, &b)) {
      d.light_time = std::max(lt_min, SimTime{std::llround((a - b).norm() / kSpeedOfLight_m_s * 1e9)});
    } else {
      d.light_time = lt_min;
      ++st.light_time_unknown;
    }
  }
  d.jitter = DrawJitter(seq);
  d.burst = BurstDelay(sent);
  d.deliver = d.transmitted + p_.delay + d.burst + d.light_time + d.jitter;
  if (!p_.allow_reorder && d.deliver < s_.last_deliver) {
    d.deliver = s_.last_deliver;
    d.held = true;
    ++st.held;
  }
  s_.last_deliver = std::max(s_.last_deliver, d.deliver);
  const SimTime latency = d.deliver - sent;
  d.late = p_.late_after.ns > 0 && latency > p_.late_after;
  if (d.late) ++st.late;
  ++st.delivered;
  st.latency_min = std::min(st.latency_min, latency);
  st.latency_max = std::max(st.latency_max, latency);
  const double l = static_cast<double>(latency.ns);
  st.latency_sum_ns += l;
  st.latency_sum_sq_ns2 += l * l;
  return d;
}

// ---- Network ----

Network::Network(std::uint32_t n, std::uint64_t run_seed) : n_(n), seed_(run_seed) {
  FAST_CHECK(n <= 4096, "isc: a network has at most 4096 spacecraft");
  index_.assign(static_cast<std::size_t>(n) * n, -1);
}

core::Status Network::Add(std::uint32_t from, std::uint32_t to, const LinkParams& p) {
  if (from >= n_ || to >= n_)
    return core::Error{fmt::format("isc link {} -> {}: spacecraft ids must be below {}", from, to, n_)};
  int& slot = index_[static_cast<std::size_t>(from) * n_ + to];
  if (slot >= 0) return core::Error{fmt::format("isc link {} -> {}: given twice", from, to)};
  auto link = Link::Create(p, {seed_, from, to});
  if (!link.ok()) return link.error();
  slot = static_cast<int>(links_.size());
  links_.push_back(std::move(*link));
  return {};
}

Link* Network::Find(std::uint32_t from, std::uint32_t to) {
  if (from >= n_ || to >= n_) return nullptr;
  const int k = index_[static_cast<std::size_t>(from) * n_ + to];
  return k < 0 ? nullptr : &links_[static_cast<std::size_t>(k)];
}

const Link* Network::Find(std::uint32_t from, std::uint32_t to) const {
  return const_cast<Network*>(this)->Find(from, to);
}

Decision Network::Route(std::uint32_t from, std::uint32_t to, std::uint64_t seq, SimTime sent,
                        std::size_t bytes) {
  Link* l = Find(from, to);
  if (!l) {
    ++unlinked_;
    Decision d;
    d.fate = Fate::kNoLink;
    return d;
  }
  return l->Route(seq, sent, bytes, positions_);
}

SimTime Network::MinDelay(std::uint32_t from, std::uint32_t to) const {
  const Link* l = Find(from, to);
  return l ? l->MinDelay() : kNever;
}

LinkStats Network::Total() const {
  LinkStats t;
  for (const Link& l : links_) t.Add(l.stats());
  return t;
}

void Network::Save(core::StateWriter& w) const {
  w.Tag("ISCN", "");
  w.Put<std::uint64_t>(links_.size());
  w.Put(unlinked_);
  for (const Link& l : links_) l.Save(w);
}

void Network::Load(core::StateReader& r) {
  if (!r.Expect("ISCN", "")) return;
  const auto n = r.Get<std::uint64_t>();
  r.Get(unlinked_);
  if (r.ok() && n != links_.size())
    return r.Fail(
        fmt::format("isc network: {} links in the checkpoint where the formation has {}", n, links_.size()));
  for (Link& l : links_) {
    if (!r.ok()) return;
    l.Load(r);
  }
}

}  // namespace fast::isc
