#include "fast/devices/random.h"

#include <cmath>
#include <numbers>

#include "fast/core/error.h"

namespace fast::devices {

namespace {
constexpr std::uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;  // round multipliers
constexpr std::uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;  // Weyl key increments

inline void MulHiLo(std::uint32_t a, std::uint32_t b, std::uint32_t& hi, std::uint32_t& lo) {
  const std::uint64_t p = static_cast<std::uint64_t>(a) * b;
  hi = static_cast<std::uint32_t>(p >> 32);
  lo = static_cast<std::uint32_t>(p);
}
}  // namespace

Philox4x32 Philox4x32_10(Philox4x32 c, std::array<std::uint32_t, 2> k) {
  for (int round = 0; round < 10; ++round) {
    if (round > 0) {
      k[0] += kW0;
      k[1] += kW1;
    }
    std::uint32_t hi0, lo0, hi1, lo1;
    MulHiLo(kM0, c[0], hi0, lo0);
    MulHiLo(kM1, c[2], hi1, lo1);
    c = {hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0};
  }
  return c;
}

RandomStream::RandomStream(StreamKey key) : key_(key) {
  FAST_CHECK(key.spacecraft < 65536 && key.device < 65536, "stream ids must be below 65536");
  word3_ = (key.spacecraft << 16) | key.device;
}

Philox4x32 RandomStream::Block(std::uint64_t sample, std::uint32_t block) const {
  return Philox4x32_10(
      {block, static_cast<std::uint32_t>(sample), static_cast<std::uint32_t>(sample >> 32), word3_},
      {static_cast<std::uint32_t>(key_.run_seed), static_cast<std::uint32_t>(key_.run_seed >> 32)});
}

std::array<double, 2> RandomStream::Uniforms(std::uint64_t sample, std::uint32_t block) const {
  const Philox4x32 r = Block(sample, block);
  return {UniformFrom64((static_cast<std::uint64_t>(r[0]) << 32) | r[1]),
          UniformFrom64((static_cast<std::uint64_t>(r[2]) << 32) | r[3])};
}

std::array<double, 2> RandomStream::Normals(std::uint64_t sample, std::uint32_t block) const {
  const auto u = Uniforms(sample, block);
  const double radius = std::sqrt(-2.0 * std::log(1.0 - u[0]));  // 1 - u in (0, 1]: log finite
  const double angle = 2.0 * std::numbers::pi * u[1];
  return {radius * std::cos(angle), radius * std::sin(angle)};
}

}  // namespace fast::devices
