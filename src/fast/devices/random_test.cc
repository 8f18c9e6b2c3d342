// Philox known answers, the distributions' statistics and order independence of the streams.
#include "fast/devices/random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace fast::devices {
namespace {

TEST(Philox, MatchesRandom123KnownAnswers) {
  EXPECT_EQ(Philox4x32_10({0, 0, 0, 0}, {0, 0}),
            (Philox4x32{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}));
  EXPECT_EQ(Philox4x32_10({0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}, {0xffffffff, 0xffffffff}),
            (Philox4x32{0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}));
  EXPECT_EQ(Philox4x32_10({0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0}),
            (Philox4x32{0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}));
}

TEST(RandomStream, KnownAnswersForAFixedKey) {
  const RandomStream s({0x0123456789abcdefULL, 3, 17});
  // Pinned values: a change to the key layout, the uniform or the normal transform breaks these.
  const Philox4x32 b = s.Block(1000, 2);
  const auto u = s.Uniforms(1000, 2);
  const auto z = s.Normals(1000, 2);
  std::printf("block %08x %08x %08x %08x  u %.17g %.17g  z %.17g %.17g\n", b[0], b[1], b[2], b[3], u[0], u[1],
              z[0], z[1]);
  EXPECT_EQ(b, (Philox4x32{0x4635bebd, 0x1f7707e5, 0xc1e1f8a5, 0x93d7dedb}));
  EXPECT_EQ(u[0], 0.27425758473642858);  // bit-exact: k * 2^-53
  EXPECT_EQ(u[1], 0.75735429804248555);
  EXPECT_NEAR(z[0], 0.036985907566887889, 1e-15);  // libm-dependent in the last bit
  EXPECT_NEAR(z[1], -0.79984517045098735, 1e-15);
  // The uniform is the top 53 bits of the block's first two words over 2^53.
  const std::uint64_t w = (std::uint64_t{b[0]} << 32) | b[1];
  EXPECT_EQ(u[0], static_cast<double>(w >> 11) / 9007199254740992.0);
}

TEST(RandomStream, DistinctKeysGiveDistinctBlocks) {
  const RandomStream a({1, 0, 0}), b({2, 0, 0}), c({1, 1, 0}), d({1, 0, 1});
  EXPECT_NE(a.Block(5, 0), b.Block(5, 0));
  EXPECT_NE(a.Block(5, 0), c.Block(5, 0));
  EXPECT_NE(a.Block(5, 0), d.Block(5, 0));
  EXPECT_NE(a.Block(5, 0), a.Block(6, 0));
  EXPECT_NE(a.Block(5, 0), a.Block(5, 1));
  EXPECT_NE(a.Block(std::uint64_t{1} << 32, 0), a.Block(0, 0));  // the high word of the sample counts
}

// n = 2^20 draws: the sample mean of a unit-variance variable has standard error 1/sqrt(n) = 9.8e-4,
// the sample variance of a normal sqrt(2/n) = 1.4e-3; bounds are 5 standard errors (a false failure
// once in 1.7 million seeds), and the values here are fixed by the seed.
TEST(RandomStream, MeanAndVarianceWithinFiveStandardErrors) {
  const RandomStream s({42, 1, 2});
  constexpr int kN = 1 << 20;
  double su = 0, suu = 0, sz = 0, szz = 0, sz3 = 0, sz4 = 0;
  double umin = 1, umax = 0;
  for (int i = 0; i < kN / 2; ++i) {
    const auto u = s.Uniforms(static_cast<std::uint64_t>(i), 0);
    const auto z = s.Normals(static_cast<std::uint64_t>(i), 1);
    for (int k = 0; k < 2; ++k) {
      su += u[k];
      suu += u[k] * u[k];
      umin = std::min(umin, u[k]);
      umax = std::max(umax, u[k]);
      sz += z[k];
      szz += z[k] * z[k];
      sz3 += z[k] * z[k] * z[k];
      sz4 += z[k] * z[k] * z[k] * z[k];
    }
  }
  const double n = kN;
  const double mu = su / n, vu = suu / n - mu * mu;
  const double mz = sz / n, vz = szz / n - mz * mz;
  std::printf("uniform mean %.6f var %.6f [%.3g, %.3g]; normal mean %.6f var %.6f skew %.5f kurt %.5f\n", mu,
              vu, umin, umax, mz, vz, sz3 / n, sz4 / n);
  EXPECT_GE(umin, 0.0);
  EXPECT_LT(umax, 1.0);
  EXPECT_NEAR(mu, 0.5, 5 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(vu, 1.0 / 12.0, 5 * std::sqrt(1.0 / 180.0 / n));  // var of (u - 1/2)^2 is 1/180
  EXPECT_NEAR(mz, 0.0, 5 / std::sqrt(n));
  EXPECT_NEAR(vz, 1.0, 5 * std::sqrt(2.0 / n));
  EXPECT_NEAR(sz3 / n, 0.0, 5 * std::sqrt(15.0 / n));  // var of z^3 is 15
  EXPECT_NEAR(sz4 / n, 3.0, 5 * std::sqrt(96.0 / n));  // var of z^4 is 105 - 9
}

TEST(RandomStream, OrderOfDrawsDoesNotMatter) {
  const RandomStream a({7, 0, 1}), b({7, 0, 2});
  std::array<double, 2> a_first[100], b_second[100], b_first[100], a_second[100];
  for (int i = 0; i < 100; ++i) {
    a_first[i] = a.Normals(static_cast<std::uint64_t>(i), 0);
    b_second[i] = b.Normals(static_cast<std::uint64_t>(i), 0);
  }
  for (int i = 99; i >= 0; --i) {
    b_first[i] = b.Normals(static_cast<std::uint64_t>(i), 0);
    a_second[i] = a.Normals(static_cast<std::uint64_t>(i), 0);
  }
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(a_first[i], a_second[i]);
    EXPECT_EQ(b_first[i], b_second[i]);
  }
}

}  // namespace
}  // namespace fast::devices
