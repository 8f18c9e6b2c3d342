// The inter-spacecraft communication (ISC) link model (paper Section III.C): what happens
// to a message on one directed link (from, to) between leaving the sender and reaching the receiver.
// Link effects are physics and live here, never in a HYDRA connector (DESIGN.md section 1), so every
// transport gives the same simulated behaviour.
//
// One message, in this order (the first cause that applies is the one counted):
//   1. size: a message larger than max_bytes is refused by the sender's radio (kSize);
//   2. rate: the radio sends at most K messages in any sliding window W (K = max(1, floor(rate)),
//      W = K / rate: a sliding second for a whole-number rate); others are dropped (kRate);
//   3. queue (with a data rate): the radio's transmit queue holds the bytes of the messages waiting
//      or on the air; a message whose bytes with those ahead of it exceed queue_bytes is dropped at
//      the send (kQueue) and uses no rate slot;
//   4. window: a message sent (true time) inside a dropout window [from, to) is lost (kWindow);
//   5. random: independent loss with probability drop_probability (kRandom);
//   6. burst: Gilbert-Elliott loss: loss_good or loss_bad in the chain's state (kBurst);
//   7. delivered at transmitted + delay + burst delay + light time (range / c at send time) +
//      jitter, and never before an earlier delivered message of the link (FIFO) unless
//      allow_reorder. The burst delay is the extra of every delay burst whose [from, to) holds the
//      send time (overlapping bursts add): a congested or re-routed link, e.g. +100 ms for a few
//      seconds. `transmitted` is the send time without a data rate.
// Messages lost at 4-6 were on the air: they occupied the transmitter as delivered ones do.
//
// Data rate (data_rate_bps R > 0; 0 leaves the link as if transmission took no time): the link has
// one transmitter, which sends its messages one after another in the order presented. A message of
// B bytes is on the air for 8 * (max(B, 1) + frame_overhead_bytes) / R seconds (a frame carries at
// least one byte); it starts at its send or when the transmitter frees, whichever is later, and
// `transmitted` is its end. The transmitter's clock is kept exactly, in ns and a remainder in
// 1 / R ns, so a burst of equal messages ends at sent + ceil(k * 8 (B + overhead) * 1e9 / R) ns
// after k of them, without a rounding per message; `transmitted` is that end rounded up to the ns
// (a message has not arrived before its last bit left). The queue counts message bytes (max(B, 1),
// not the overhead) from the send to the end of the message's transmission; sends are presented in
// time order, as a sender's are. queue_bytes 0: unbounded (a backlog only delays). Dropout windows,
// delay bursts and light time are taken at the send time, as without a data rate.
//
// MinDelay adds the air time of the smallest message (1 byte + overhead, rounded up to the ns): a
// message starts no earlier than its send and is no shorter, so every delivery is at least that
// much later, and the lockstep lookahead it bounds stays safe.
//
// Determinism: every draw is a pure function of (run seed, from, to, the sender's sequence number,
// draw index), from a counter-based Philox stream (devices/random.h): not of a shared generator's
// call order, thread count or process split. The only state is what a real link has: the burst
// chain (advanced once per message presented on the link, whatever its fate, in sequence order:
// a link has one sender, so this order is fixed), the FIFO's last delivery time and the rate
// limiter's recent send times, and the transmitter's busy time and queue. Messages must be
// presented in increasing sequence number.
//
// Jitter is bounded: Gaussian with sigma `jitter` drawn again (next stream block) until it falls in
// [-min(b, delay), b], b = jitter_truncation_sigma * sigma (4 by default), or uniform on the same
// interval with b = `jitter` (the half-width). With delay >= b the distribution is symmetric and
// latency >= delay - b; with a smaller delay it is cut at the send (never delivered before it was
// sent) and its mean moves up.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"

namespace fast::isc {

using core::SimTime;

inline constexpr double kSpeedOfLight_m_s = 299792458.0;
// MinDelay of a pair with no link: nothing is ever delivered, so it never bounds a lookahead.
inline constexpr SimTime kNever{std::numeric_limits<std::int64_t>::max()};

// A dropout window: messages sent at true time in [from, to) are lost.
struct Window {
  SimTime from, to;
};

// Two-state burst loss (Gilbert-Elliott). Per message on the link the chain first moves (good -> bad
// with p_good_bad, bad -> good with p_bad_good), then the message is lost with the state's loss
// probability. The link starts good. Inert with the defaults.
struct GilbertElliott {
  double p_good_bad = 0;
  double p_bad_good = 1;
  double loss_good = 0;
  double loss_bad = 1;
  // Stationary probability of the bad state, p_good_bad / (p_good_bad + p_bad_good).
  double StationaryBad() const;
  // Long-run loss fraction, pi_bad * loss_bad + pi_good * loss_good.
  double StationaryLoss() const;
  // Mean number of consecutive messages in the bad state, 1 / p_bad_good.
  double MeanBadRun() const { return 1.0 / p_bad_good; }
};

// A delay burst: messages sent at true time in [from, to) take `extra` longer (>= 0).
struct DelayBurst {
  SimTime from, to, extra;
};

enum class JitterShape { kGaussian, kUniform };

struct LinkParams {
  SimTime delay;  // fixed part of the latency, >= 0
  JitterShape jitter_shape = JitterShape::kGaussian;
  SimTime jitter;                        // Gaussian: 1 sigma; uniform: half-width; >= 0
  double jitter_truncation_sigma = 4.0;  // Gaussian: bound b in sigmas, in (0, 10]
  bool allow_reorder = false;            // false: FIFO, no message overtakes an earlier one
  bool light_time = false;               // add range / c, range between the two at send time
  double min_range_m = 0;                // light time: the closest the two come (bounds MinDelay)
  std::vector<Window> dropouts;          // any order, may overlap
  std::vector<DelayBurst> delay_bursts;  // any order, may overlap (extras add)
  double drop_probability = 0;           // independent loss per message, [0, 1]
  GilbertElliott gilbert_elliott;        // each probability in [0, 1]; p_bad_good > 0
  int max_bytes = 512;                   // larger messages are refused, >= 1
  double max_rate_hz = 0;                // messages per second; 0: unlimited; <= 1e5
  SimTime late_after;                    // a delivered message slower than this is late; 0: none
  std::int64_t data_rate_bps = 0;        // transmitter bit rate; 0: unlimited (no air time); <= 1e12
  int frame_overhead_bytes = 0;          // on the air with every message (framing), [0, 65536]
  std::int64_t queue_bytes = 0;          // transmit queue limit in message bytes; 0: unbounded

  // The jitter bound b in ns.
  SimTime JitterBound() const;
  // The ranges and combinations Link::Create refuses; the error's key is the member
  // ("data_rate_bps", "delay_bursts[1].extra", "gilbert_elliott.loss_bad").
  core::Status Check() const;
};

// What happened to a message.
// kNoLink: the pair has no link (Network only).
// kQueue: the transmit queue was full (data rate).
enum class Fate : std::uint8_t { kDelivered, kWindow, kRandom, kBurst, kSize, kRate, kNoLink, kQueue };

struct LinkStats {
  std::int64_t sent = 0;                // messages presented to the link
  std::int64_t delivered = 0;           // given a delivery time
  std::int64_t dropped_window = 0;      // sent inside a dropout window
  std::int64_t dropped_random = 0;      // independent loss
  std::int64_t dropped_burst = 0;       // Gilbert-Elliott loss
  std::int64_t dropped_size = 0;        // larger than max_bytes
  std::int64_t dropped_rate = 0;        // beyond max_rate_hz (rate-limited)
  std::int64_t dropped_queue = 0;       // the transmit queue was full (queue_bytes)
  std::int64_t late = 0;                // delivered, latency > late_after
  std::int64_t held = 0;                // delivered later than drawn, behind an earlier message (FIFO)
  std::int64_t light_time_unknown = 0;  // no position: the light-time lower bound was used
  SimTime latency_min = kNever, latency_max{std::numeric_limits<std::int64_t>::min()};
  double latency_sum_ns = 0, latency_sum_sq_ns2 = 0;  // of delivered messages

  std::int64_t dropped() const {
    return dropped_window + dropped_random + dropped_burst + dropped_size + dropped_rate + dropped_queue;
  }
  double latency_mean_s() const;
  double latency_rms_about_mean_s() const;  // the latency's standard deviation
  void Add(const LinkStats& o);             // sums (min and max of both)
};

// One message's decision.
struct Decision {
  Fate fate = Fate::kDelivered;
  SimTime deliver;      // true delivery time (kDelivered)
  SimTime transmitted;  // the end of its transmission (its send time without a data rate)
  SimTime light_time;   // its light-time part
  SimTime burst;        // its delay-burst part
  SimTime jitter;       // the jitter drawn
  bool held = false;    // moved later by FIFO
  bool bad = false;     // the burst chain's state for this message
  bool late = false;
};

// Positions for the light-time delay. Must be a function of (spacecraft, t) for lockstep runs to be
// deterministic.
class PositionSource {
 public:
  virtual ~PositionSource() = default;
  // Inertial position (m) of spacecraft `id` at true time t; false when unknown.
  virtual bool Position(std::uint32_t id, SimTime t, Eigen::Vector3d* p_W) = 0;
};

struct LinkKey {
  std::uint64_t run_seed = 0;
  std::uint32_t from = 0, to = 0;  // spacecraft ids < 65536, from != to
};

// A message in the transmit queue: its bytes (max(B, 1)) until its transmission ends (ns, rounded
// up).
struct Queued {
  SimTime end;
  std::int64_t bytes = 0;
};

// The link's state: copyable (checkpoint, restore, Monte Carlo clones).
struct LinkState {
  bool bad = false;                                                // burst chain
  bool any = false;                                                // a message was presented
  std::uint64_t last_seq = 0;                                      // its sequence number
  SimTime last_deliver{std::numeric_limits<std::int64_t>::min()};  // FIFO
  std::vector<SimTime> recent;  // rate limiter: the last K accepted send times (a ring)
  std::size_t recent_next = 0, recent_count = 0;
  // Transmitter (data rate): free from tx_free + tx_free_rem / data_rate_bps ns, exactly.
  SimTime tx_free{std::numeric_limits<std::int64_t>::min()};
  std::int64_t tx_free_rem = 0;  // [0, data_rate_bps)
  // Bounded queue: a ring of the messages not yet transmitted, oldest first, and their bytes.
  std::vector<Queued> queue;
  std::size_t queue_head = 0, queue_count = 0;
  std::int64_t queued_bytes = 0;
  LinkStats stats;
};

class Link {
 public:
  // Validates the parameters (LinkParams::Check); errors name the link and key, e.g.
  // "isc link 0 -> 1: drop_probability must be in [0, 1] (got 1.5)", with Error::key the member.
  static core::Result<Link> Create(const LinkParams& p, const LinkKey& key);

  const LinkParams& params() const { return p_; }
  const LinkKey& key() const { return key_; }
  // The smallest latency the link can give: delay - min(b, delay) + floor(min_range / c) if
  // light_time + the air time of a 1-byte message with a data rate. Every delivery is at least
  // this long after its send.
  SimTime MinDelay() const;

  // Decides one message. `seq` (the sender's sequence number) must exceed the previous one on this
  // link; `sent` is the true time of sending; `positions` serves light time (may be null if the
  // link has no light time). Allocates nothing, except when a bounded queue holds more messages
  // than its ring has held before (it starts at min(queue_bytes, 256) and doubles).
  Decision Route(std::uint64_t seq, SimTime sent, std::size_t bytes, PositionSource* positions);

  const LinkStats& stats() const { return s_.stats; }
  const LinkState& state() const { return s_; }
  void set_state(const LinkState& s);
  // Checkpoints: the LinkState, tagged with the link's ends ("0->1"). Load reads into a link made
  // with the same parameters (the rate limiter's ring has the size they give it; a queue must fit
  // queue_bytes).
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

  // The stream: uniform [0, 1) pair and standard-normal pair of block `block` of message `seq`.
  std::array<double, 2> Uniforms(std::uint64_t seq, std::uint32_t block) const;
  std::array<double, 2> Normals(std::uint64_t seq, std::uint32_t block) const;

 private:
  Link(const LinkParams& p, const LinkKey& key);
  SimTime DrawJitter(std::uint64_t seq) const;
  bool RateAllows(SimTime sent) const;
  void RateAccept(SimTime sent);
  bool InWindow(SimTime sent) const;
  SimTime BurstDelay(SimTime sent) const;
  SimTime AirTime(std::int64_t bytes) const;
  bool QueueAllows(SimTime sent, std::int64_t bytes);
  SimTime Transmit(SimTime sent, std::int64_t bytes);

  LinkParams p_;
  LinkKey key_;
  std::uint32_t word3_ = 0;
  std::int64_t rate_k_ = 0;  // K
  SimTime rate_w_;           // W
  std::int64_t bound_ns_ = 0, lower_ns_ = 0;
  LinkState s_;
};

// The links of a formation of `n` spacecraft (n <= 4096): at most one per ordered pair. A message on
// a pair without a link is not delivered (counted in unlinked()).
class Network {
 public:
  Network(std::uint32_t n, std::uint64_t run_seed);
  std::uint32_t size() const { return n_; }
  std::uint64_t run_seed() const { return seed_; }
  // Adds the link from -> to; refuses bad ids, a second link for a pair, and bad parameters.
  core::Status Add(std::uint32_t from, std::uint32_t to, const LinkParams& p);
  Link* Find(std::uint32_t from, std::uint32_t to);
  const Link* Find(std::uint32_t from, std::uint32_t to) const;
  // Served to every link with light time; must outlive the network's use.
  void set_positions(PositionSource* p) { positions_ = p; }
  PositionSource* positions() const { return positions_; }

  // Decides a message: kDelivered with a delivery time, a drop, or kNoLink.
  Decision Route(std::uint32_t from, std::uint32_t to, std::uint64_t seq, SimTime sent, std::size_t bytes);
  // kNever for a pair without a link.
  SimTime MinDelay(std::uint32_t from, std::uint32_t to) const;
  std::int64_t unlinked() const { return unlinked_; }
  // Sum over every link.
  LinkStats Total() const;
  // Checkpoints: every link's state in the order they were added, and the unlinked count. Load reads
  // into a network with the same links; another number of links fails the reader, and so does
  // another pair (each link's tag names it).
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 private:
  std::uint32_t n_;
  std::uint64_t seed_;
  std::vector<int> index_;  // n * n: index into links_, or -1
  std::vector<Link> links_;
  PositionSource* positions_ = nullptr;
  std::int64_t unlinked_ = 0;
};

}  // namespace fast::isc
