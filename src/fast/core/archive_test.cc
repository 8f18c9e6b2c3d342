#include "fast/core/archive.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace fast::core {
namespace {

TEST(Archive, RoundTripsEveryKindOfValueBitForBit) {
  StateWriter w;
  w.Tag("TEST", "part");
  w.Put<std::int64_t>(-42);
  w.Put<double>(std::nextafter(1.0, 2.0));
  w.Put<double>(-0.0);
  w.PutVector(std::vector<double>{1.5, std::numeric_limits<double>::denorm_min()});
  w.PutString("robot1");
  StateReader r(w.bytes());
  EXPECT_TRUE(r.Expect("TEST", "part"));
  EXPECT_EQ(r.Get<std::int64_t>(), -42);
  EXPECT_EQ(r.Get<double>(), std::nextafter(1.0, 2.0));
  const double z = r.Get<double>();
  EXPECT_TRUE(std::signbit(z));
  std::vector<double> v;
  r.GetVector(v);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1], std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(r.GetString(), "robot1");
  EXPECT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.remaining(), 0u);
}

TEST(Archive, TruncationIsReportedWithTheByteAndLaterReadsAreZero) {
  StateWriter w;
  w.Put<std::int32_t>(7);
  StateReader r(std::span<const std::uint8_t>(w.bytes().data(), 3));
  EXPECT_EQ(r.Get<std::int32_t>(), 0);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "truncated: 4 bytes needed at byte 0, 3 left");
  EXPECT_EQ(r.Get<std::int64_t>(), 0);
  EXPECT_EQ(r.error(), "truncated: 4 bytes needed at byte 0, 3 left");  // the first failure is kept
}

TEST(Archive, ALengthPastTheEndIsRefusedBeforeAnyAllocation) {
  StateWriter w;
  w.Put<std::uint64_t>(std::uint64_t{1} << 60);  // a corrupt length
  StateReader r(w.bytes());
  std::vector<double> v;
  r.GetVector(v);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(v.empty());
  EXPECT_EQ(r.error(), "a length of 1152921504606846976 at byte 0 runs past the end (0 bytes left)");
}

TEST(Archive, AnotherPartThanExpectedNamesBoth) {
  StateWriter w;
  w.Tag("GYRO", "g1");
  StateReader r(w.bytes());
  EXPECT_FALSE(r.Expect("STRK", "g1"));
  EXPECT_EQ(r.error(), "at byte 0: found part 'GYRO' g1, expected 'STRK' g1");
}

TEST(Archive, AFixedSizeSpanRefusesAnotherLength) {
  StateWriter w;
  w.PutVector(std::vector<double>{1, 2, 3});
  StateReader r(w.bytes());
  double out[2];
  r.GetSpan(std::span<double>(out), "x");
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "x: 3 elements where the model has 2");
}

}  // namespace
}  // namespace fast::core
