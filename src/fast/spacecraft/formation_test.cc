// Coupling clusters (formation.h): a 1 kHz relative-sensing pair runs 1 ms sub-windows on its own
// task while the rest of the formation keeps the long window, with the same bits as the global
// schedule (every spacecraft exchanging every tick).
#include "fast/spacecraft/formation.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "test_formation.h"

namespace fast::spacecraft {
namespace {

using testing::Build;
using testing::ExpectSame;
using testing::Pair;
using testing::Wired;

TEST(Clusters, AOneKilohertzPairShortensItsOwnWindowOnlyWithTheBitsOfTheGlobalWindow) {
  for (Timing timing : {Timing::kGlobal, Timing::kLocal}) {
    const Pair per_pair{.global_window = false}, global{.global_window = true};
    Wired one = Build(10, 1, timing, nullptr, &per_pair), two = Build(10, 2, timing, nullptr, &per_pair);
    Wired g1 = Build(10, 1, timing, nullptr, &global), g2 = Build(10, 2, timing, nullptr, &global);
    for (Wired* w : {&one, &two, &g1, &g2}) ASSERT_TRUE(w->f->RunLockstep(SimTime::Seconds(4)).ok());
    // Telemetry (values and times), messages delivered and the pair's every-tick reads.
    ExpectSame(one, two);
    ExpectSame(one, g1);
    ExpectSame(one, g2);
    // The pair is one cluster with 1 ms sub-windows; the formation window is the 20 ms link.
    Formation& f = *one.f;
    EXPECT_EQ(f.window().ns, SimTime::Milliseconds(20).ns);
    EXPECT_EQ(f.clusters(), 9);
    EXPECT_EQ(f.cluster_of(0), f.cluster_of(1));
    EXPECT_EQ(f.sub_window(0).ns, SimTime::Milliseconds(1).ns);
    EXPECT_EQ(f.sub_window(1).ns, SimTime::Milliseconds(1).ns);
    for (int i = 2; i < 10; ++i) EXPECT_EQ(f.sub_window(i).ns, SimTime::Milliseconds(20).ns) << i;
    EXPECT_FALSE(f.global_schedule());
    EXPECT_EQ(f.step().ns, SimTime::Milliseconds(20).ns);
    EXPECT_EQ(f.Schedule(), "lockstep window 20 ms; cluster {sc0, sc1}: 1 ms sub-windows");
    // One formation exchange per 20 ms against one per tick.
    EXPECT_EQ(f.exchange_stats().windows, 200);
    EXPECT_TRUE(g1.f->global_schedule());
    EXPECT_EQ(g1.f->window().ns, SimTime::Milliseconds(20).ns);
    EXPECT_EQ(g1.f->step().ns, SimTime::Milliseconds(1).ns);
    EXPECT_EQ(g1.f->exchange_stats().windows, 4000);
    EXPECT_EQ(g1.f->Schedule(),
              "lockstep window 20 ms; cluster {sc0, sc1}: 1 ms sub-windows; every spacecraft exchanges "
              "every 1 ms (global_window)");
    // The pair read each other at every tick, and messages (sc0 -> sc1 on the 1 ms link) arrived.
    for (int i = 0; i < 2; ++i) {
      const auto& reads = one.reads[static_cast<std::size_t>(i)];
      ASSERT_EQ(reads.size(), 4000u) << i;
      for (std::size_t k = 0; k < reads.size(); ++k) ASSERT_GT(reads[k], 5.0) << i << " tick " << k;
    }
    EXPECT_GT(one.received[1].size(), 300u);
    EXPECT_GT(one.received[2].size(), 300u);
    EXPECT_EQ(f.exchange_stats().late, 0);
    EXPECT_EQ(g1.f->exchange_stats().late, 0);
    EXPECT_EQ(f.exchange_stats().routed, g1.f->exchange_stats().routed);
  }
}

std::vector<std::uint8_t> Bytes(const Formation& f) {
  core::StateWriter w;
  f.Save(w);
  return w.bytes();
}

// A checkpoint at a window boundary holds both board versions: loaded into a formation built the
// same way, it runs on to the same state, byte for byte, as the one that was never interrupted.
TEST(Clusters, AFormationWithAPairResumesFromItsCheckpointBitForBit) {
  const Pair per_pair;
  Wired a = Build(10, 2, Timing::kLocal, nullptr, &per_pair),
        b = Build(10, 1, Timing::kLocal, nullptr, &per_pair);
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(2)).ok());
  const std::vector<std::uint8_t> saved = Bytes(*a.f);
  core::StateReader r(saved);
  b.f->Load(r);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(Bytes(*b.f), saved);
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(4)).ok());
  ASSERT_TRUE(b.f->RunLockstep(SimTime::Seconds(4)).ok());
  EXPECT_EQ(Bytes(*a.f), Bytes(*b.f));
  const auto& ra = a.reads[0];
  const auto& rb = b.reads[0];
  ASSERT_EQ(rb.size(), 2000u);
  EXPECT_EQ(std::memcmp(ra.data() + 2000, rb.data(), 2000 * sizeof(double)), 0);
}

TEST(Clusters, WithoutShortCouplingsEverySpacecraftIsAClusterOfItsOwn) {
  Wired w = Build(10, 2, Timing::kGlobal);
  EXPECT_EQ(w.f->clusters(), 10);
  EXPECT_EQ(w.f->window().ns, SimTime::Milliseconds(20).ns);
  EXPECT_EQ(w.f->sub_window(3).ns, SimTime::Milliseconds(20).ns);
  EXPECT_FALSE(w.f->global_schedule());
  EXPECT_EQ(w.f->Schedule(), "lockstep window 20 ms");
}

}  // namespace
}  // namespace fast::spacecraft
