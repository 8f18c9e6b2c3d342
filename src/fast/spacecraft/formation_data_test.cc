// A whole formation's mutable state as plain data (FormationData): captured mid-run and restored
// into a second formation built the same way, both run on to the end with identical telemetry,
// messages and sensor reads; the capture is independent of the formation; the restored formation's
// checkpoint bytes are the source's; a formation built otherwise is refused.
#include "fast/spacecraft/formation_data.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "test_formation.h"

namespace fast::spacecraft {
namespace {

using testing::Build;
using testing::Wired;

std::vector<std::uint8_t> Bytes(const Formation& f) {
  core::StateWriter w;
  f.Save(w);
  return w.bytes();
}

// Forgets what b recorded before the restore, so that its outputs are the rows after it.
void ForgetOutputs(Wired& b) {
  for (int i = 0; i < b.f->size(); ++i) {
    b.f->at(i).telemetry().values.clear();
    b.f->at(i).telemetry().times.clear();
    b.received[static_cast<std::size_t>(i)].clear();
    b.reads[static_cast<std::size_t>(i)].clear();
  }
}

// a's outputs after the first `rows` telemetry rows and `received` messages of each spacecraft
// equal b's.
void ExpectSameTail(const Wired& a, const std::vector<std::size_t>& rows,
                    const std::vector<std::size_t>& received, const Wired& b) {
  for (int i = 0; i < a.f->size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Telemetry& x = a.f->at(i).telemetry();
    const Telemetry& y = b.f->at(i).telemetry();
    ASSERT_EQ(x.rows() - rows[k], y.rows()) << i;
    ASSERT_GT(y.rows(), 0u);
    const std::size_t nc = x.columns.size();
    EXPECT_EQ(0,
              std::memcmp(x.values.data() + rows[k] * nc, y.values.data(), y.values.size() * sizeof(double)))
        << i;
    for (std::size_t r = 0; r < y.rows(); ++r)
      for (int c = 0; c < 4; ++c)
        ASSERT_EQ(x.times[(rows[k] + r) * 5 + c], y.times[r * 5 + c]);  // wall_ns aside
    const auto& ra = a.received[k];
    const std::vector<std::uint64_t> tail(ra.begin() + static_cast<std::ptrdiff_t>(received[k]), ra.end());
    EXPECT_EQ(tail, b.received[k]) << i;
    EXPECT_GT(tail.size(), 100u);
  }
}

TEST(FormationData, ARestoredFormationRunsOnWithTheSameOutputs) {
  for (Timing timing : {Timing::kGlobal, Timing::kLocal}) {
    Wired a = Build(3, 2, timing), b = Build(3, 1, timing);
    ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(4)).ok());
    std::vector<std::size_t> rows, received;
    for (int i = 0; i < 3; ++i) {
      rows.push_back(a.f->at(i).telemetry().rows());
      received.push_back(a.received[static_cast<std::size_t>(i)].size());
    }
    const FormationData d = Capture(*a.f);
    EXPECT_EQ(d.now, SimTime::Seconds(4));
    ASSERT_EQ(d.spacecraft.size(), 3u);
    const core::Status st = Restore(*b.f, d);
    ASSERT_TRUE(st.ok()) << st.message();
    // The checkpoint of the restored formation is the source's, byte for byte.
    EXPECT_EQ(Bytes(*a.f), Bytes(*b.f));
    ForgetOutputs(b);
    ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(10)).ok());
    ASSERT_TRUE(b.f->RunLockstep(SimTime::Seconds(10)).ok());
    ExpectSameTail(a, rows, received, b);
    EXPECT_EQ(Bytes(*a.f), Bytes(*b.f));
  }
}

// Without the board's published states the restored formation differs: the test above can fail.
TEST(FormationData, ARestoreWithoutTheBoardDiverges) {
  Wired a = Build(3, 1, Timing::kGlobal), b = Build(3, 1, Timing::kGlobal),
        fresh = Build(3, 1, Timing::kGlobal);
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(4)).ok());
  ASSERT_TRUE(fresh.f->RunLockstep(SimTime::Milliseconds(100)).ok());
  FormationData d = Capture(*a.f);
  d.board = Capture(*fresh.f).board;
  ASSERT_TRUE(Restore(*b.f, d).ok());
  ForgetOutputs(b);
  const std::size_t rows = a.f->at(0).telemetry().rows();
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(6)).ok());
  ASSERT_TRUE(b.f->RunLockstep(SimTime::Seconds(6)).ok());
  const Telemetry &x = a.f->at(0).telemetry(), &y = b.f->at(0).telemetry();
  ASSERT_EQ(x.rows() - rows, y.rows());
  EXPECT_NE(0, std::memcmp(x.values.data() + rows * x.columns.size(), y.values.data(),
                           y.values.size() * sizeof(double)));
}

TEST(FormationData, TheCaptureIsIndependentOfTheFormation) {
  Wired a = Build(3, 1, Timing::kLocal);
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(2)).ok());
  const std::vector<std::uint8_t> before = Bytes(*a.f);
  FormationData d = Capture(*a.f);
  d.now = SimTime::Seconds(99);
  d.board.clear();
  d.spacecraft[1].tick = 7;
  d.spacecraft[2].system.x[3] = 1e9;
  d.spacecraft[0].devices[0].faults.log.clear();
  EXPECT_EQ(Bytes(*a.f), before);
}

TEST(FormationData, AFormationBuiltOtherwiseIsRefusedAndUnchanged) {
  Wired a = Build(3, 1, Timing::kGlobal), two = Build(2, 1, Timing::kGlobal),
        b = Build(3, 1, Timing::kGlobal);
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(1)).ok());
  const FormationData d = Capture(*a.f);
  const std::vector<std::uint8_t> b0 = Bytes(*b.f);
  EXPECT_EQ(Restore(*two.f, d).message(), "formation: data of 3 local spacecraft where it runs 2");
  FormationData bad = d;
  bad.spacecraft[2].devices.pop_back();
  EXPECT_EQ(Restore(*b.f, bad).message(),
            "spacecraft 'sc2': devices: 4 states where the spacecraft has 5 devices");
  bad = d;
  bad.window = SimTime::Milliseconds(3);
  EXPECT_EQ(Restore(*b.f, bad).message(),
            fmt::format("formation: data with a 3000000 ns window, this one's is {} ns", b.f->window().ns));
  EXPECT_EQ(Bytes(*b.f), b0);
}

}  // namespace
}  // namespace fast::spacecraft
