// The live view's copies of a run (live_feed.h): the tap's rows are the run's rows bit for bit, a
// full ring drops and counts, the feed's packets are checked, and a feed through a HYDRA server
// carries every row and ISC record of a run to the observer.
#include "fast/run/live_feed.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>

#include "fast/hydra/server.h"
#include "fast/run/simulation.h"

namespace fast::run {
namespace {

scenario::FormationSpec Load(const std::string& file, double duration_s) {
  auto s = scenario::LoadScenario(file);
  EXPECT_TRUE(s.ok()) << s.error().message;
  RunOptions o;
  o.duration_s = duration_s;
  return Resolve(*s, o);
}

std::unique_ptr<Simulation> Built(const scenario::FormationSpec& spec) {
  SimulationOptions so;
  so.fsw.run_id = "feed" + std::to_string(::getpid());
  auto sim = Simulation::Build(spec, std::move(so));
  EXPECT_TRUE(sim.ok()) << sim.error().message;
  return sim.ok() ? std::move(*sim) : nullptr;
}

// Same columns and the same rows, bit for bit.
void ExpectSameRows(const spacecraft::Telemetry& a, const spacecraft::Telemetry& b) {
  EXPECT_EQ(a.time_columns, b.time_columns);
  EXPECT_EQ(a.columns, b.columns);
  ASSERT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.times, b.times);
  ASSERT_EQ(a.values.size(), b.values.size());
  EXPECT_TRUE(a.values.empty() || std::memcmp(a.values.data(), b.values.data(), a.values.size() * 8) == 0);
}

TEST(RowTap, CopiesEveryRowTheRunRecordsBitForBit) {
  const auto spec = Load(std::string(FAST_RUN_TESTDATA) + "/two_robots.yaml", 3);
  auto sim = Built(spec);
  ASSERT_TRUE(sim);
  auto tap = RowTap::Attach(sim->formation());
  std::vector<spacecraft::Telemetry> mirror = tap->Columns();
  // Drained between chunks, as an observer thread would (here on the running thread).
  ASSERT_TRUE(sim->Run({}, 10, {},
                       [&](core::SimTime) {
                         tap->Drain(mirror);
                         return true;
                       })
                  .ok());
  tap->Drain(mirror);
  EXPECT_EQ(tap->dropped(), 0);
  for (int i = 0; i < sim->formation().size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_GT(mirror[static_cast<std::size_t>(i)].rows(), 10u);
    ExpectSameRows(mirror[static_cast<std::size_t>(i)], sim->formation().at(i).telemetry());
  }
}

TEST(RowTap, AFullRingDropsTheNewRowsAndCountsThem) {
  const auto spec = Load(std::string(FAST_RUN_TESTDATA) + "/two_robots.yaml", 3);
  auto sim = Built(spec);
  ASSERT_TRUE(sim);
  auto tap = RowTap::Attach(sim->formation(), 5);
  ASSERT_TRUE(sim->Run({}, 10).ok());
  std::vector<spacecraft::Telemetry> mirror = tap->Columns();
  tap->Drain(mirror);
  std::int64_t rows = 0;
  for (int i = 0; i < sim->formation().size(); ++i) {
    const spacecraft::Telemetry& t = sim->formation().at(i).telemetry();
    const spacecraft::Telemetry& m = mirror[static_cast<std::size_t>(i)];
    rows += static_cast<std::int64_t>(t.rows());
    ASSERT_EQ(m.rows(), 5u);
    // The first five rows are kept, the rest were dropped.
    EXPECT_TRUE(std::equal(m.times.begin(), m.times.end(), t.times.begin()));
  }
  EXPECT_EQ(tap->dropped(), rows - 10);
}

TEST(ViewFeed, PacketsAreCheckedAndRowsAreNotTakenTwice) {
  LiveMirror m;
  m.telemetry.resize(2);
  ViewFeedPacket rows;
  rows.kind = ViewFeedPacket::kRows;
  rows.spacecraft = 1;
  rows.times = {0, 0, 10, 5};
  rows.values = {1.5, 2.5};
  EXPECT_EQ(ApplyViewFeed(rows, m).message(), "view feed: rows of spacecraft 1 before its columns");
  ViewFeedPacket cols;
  cols.kind = ViewFeedPacket::kColumns;
  cols.spacecraft = 1;
  cols.time_columns = {"tick", "true_ns"};
  cols.columns = {"x"};
  ASSERT_TRUE(ApplyViewFeed(cols, m).ok());
  ASSERT_TRUE(ApplyViewFeed(cols, m).ok());  // again (every second): no change
  ASSERT_TRUE(ApplyViewFeed(rows, m).ok());
  ASSERT_TRUE(ApplyViewFeed(rows, m).ok());  // the same rows again: skipped
  EXPECT_EQ(m.telemetry[1].times, (std::vector<std::int64_t>{0, 0, 10, 5}));
  EXPECT_EQ(m.telemetry[1].values, (std::vector<double>{1.5, 2.5}));
  const LiveState s = m.State();
  EXPECT_EQ(s.telemetry[0], nullptr);
  EXPECT_EQ(s.telemetry[1], &m.telemetry[1]);
  EXPECT_DOUBLE_EQ(s.sim_s, 5e-9);
  ViewFeedPacket wide = rows;
  wide.first_row = 2;
  wide.values = {1, 2, 3};
  EXPECT_EQ(ApplyViewFeed(wide, m).message(), "view feed: rows of spacecraft 1 of the wrong width");
  ViewFeedPacket other = cols;
  other.columns = {"y"};
  EXPECT_EQ(ApplyViewFeed(other, m).message(), "view feed: spacecraft 1 changed its columns");
  other.spacecraft = 2;
  EXPECT_EQ(ApplyViewFeed(other, m).message(), "view feed: spacecraft 2 of 2");
  ViewFeedPacket isc;
  isc.kind = ViewFeedPacket::kIsc;
  isc.isc = {100, 0, 1, 1, 250, 200, 1, 0, 0, -1};
  ASSERT_TRUE(ApplyViewFeed(isc, m).ok());
  EXPECT_EQ(m.isc, (std::vector<IscRecord>{{100, 0, 1, true, 250}, {200, 1, 0, false, -1}}));
  isc.isc.pop_back();
  EXPECT_EQ(ApplyViewFeed(isc, m).message(), "view feed: ISC records of the wrong width");
}

TEST(ViewFeed, CarriesEveryRowAndIscRecordOfARunThroughHydra) {
  hydra::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;
  auto server = hydra::Server::Start(so);
  ASSERT_TRUE(server.ok()) << server.error().message;
  // The FCT robots: three spacecraft whose flight software talks over ISC.
  const auto spec = Load(std::string(FAST_RUN_TESTDATA) + "/../../../../scenarios/fct.yaml", 4);
  auto sim = Built(spec);
  ASSERT_TRUE(sim);
  const int n = sim->formation().size();
  std::mutex mu;
  LiveMirror seen;
  std::int64_t observed = 0;
  auto observer = ViewFeedObserver::Start((*server)->address(), "feedtest", n, [&](const LiveState& s) {
    std::lock_guard lock(mu);
    ++observed;
    seen.telemetry.clear();
    for (const auto* t : s.telemetry) seen.telemetry.push_back(t ? *t : spacecraft::Telemetry{});
    seen.isc = *s.isc;
    return true;
  });
  ASSERT_TRUE(observer.ok()) << observer.error().message;
  // One publisher per spacecraft, as each spacecraft process has (here all in this process).
  std::vector<std::unique_ptr<ViewFeedPublisher>> feeds;
  for (int i = 0; i < n; ++i) {
    // Each publishes its own spacecraft's ISC records.
    auto f = ViewFeedPublisher::Start((*server)->address(), "feedtest", i,
                                      RowTap::Attach(sim->formation(), 4096, i),
                                      [&, i](std::size_t from, std::vector<IscRecord>* out) {
                                        std::vector<IscRecord> all;
                                        sim->IscSince(0, &all);
                                        std::size_t k = 0;
                                        for (const auto& r : all)
                                          if (r.from == static_cast<std::uint32_t>(i) && k++ >= from)
                                            out->push_back(r);
                                      });
    ASSERT_TRUE(f.ok()) << f.error().message;
    feeds.push_back(std::move(*f));
  }
  // Every feed's link up (rows published before it would wait, as they do in a spacecraft process).
  for (int k = 0; k < 500; ++k) {
    bool up = true;
    for (const auto& f : feeds) up = up && f->consumers() == 1;
    if (up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (const auto& f : feeds) ASSERT_EQ(f->consumers(), 1u);
  ASSERT_TRUE(sim->Run({}, 10).ok());
  feeds.clear();  // each sends what is left, then ends
  // Until the observer has seen every row and record (5 s at most).
  for (int k = 0; k < 500; ++k) {
    {
      std::lock_guard lock(mu);
      bool all = seen.telemetry.size() == static_cast<std::size_t>(n);
      for (int i = 0; all && i < n; ++i)
        all = seen.telemetry[static_cast<std::size_t>(i)].rows() == sim->formation().at(i).telemetry().rows();
      if (all && seen.isc.size() == sim->isc_records().size()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  (*observer)->Stop();
  EXPECT_EQ((*observer)->refused(), 0u);
  std::lock_guard lock(mu);
  EXPECT_GT(observed, 0);
  ASSERT_EQ(seen.telemetry.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    SCOPED_TRACE(i);
    ExpectSameRows(seen.telemetry[static_cast<std::size_t>(i)], sim->formation().at(i).telemetry());
  }
  // Every record, each sender's in its own order.
  ASSERT_GT(sim->isc_records().size(), 0u);
  for (int i = 0; i < n; ++i) {
    std::vector<IscRecord> want, got;
    for (const auto& r : sim->isc_records())
      if (r.from == static_cast<std::uint32_t>(i)) want.push_back(r);
    for (const auto& r : seen.isc)
      if (r.from == static_cast<std::uint32_t>(i)) got.push_back(r);
    EXPECT_EQ(got, want) << i;
  }
}

}  // namespace
}  // namespace fast::run
