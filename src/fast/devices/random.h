// Counter-based random streams (DESIGN.md section 4): every draw is a pure function of
// (run seed, spacecraft id, device id, sample index, draw index), so results do not depend on the
// order devices are sampled in, on threads or on the standard library.
//
// Generator: Philox4x32-10 (Salmon, Moraes, Dror, Shaw, "Parallel random numbers: as easy as 1, 2,
// 3", SC'11), checked against the Random123 known-answer vectors. Key = the 64-bit run seed;
// counter = [draw index, sample index low, sample index high, spacecraft << 16 | device].
// Distributions are our own: uniform doubles from the top 53 bits of a 64-bit word, standard normals
// by the Box-Muller transform (two normals per Philox block). Raw words and uniforms are bit-exact
// everywhere; normals are bit-exact wherever std::log, std::sqrt, std::cos and std::sin round alike
// (sqrt always does; the others agree on one libm, e.g. glibc).
#pragma once

#include <array>
#include <cstdint>

namespace fast::devices {

using Philox4x32 = std::array<std::uint32_t, 4>;

// Philox4x32 with 10 rounds: one 128-bit block from a 128-bit counter and a 64-bit key.
Philox4x32 Philox4x32_10(Philox4x32 counter, std::array<std::uint32_t, 2> key);

// A uniform double in [0, 1) from the top 53 bits of w: k * 2^-53, k in [0, 2^53).
inline double UniformFrom64(std::uint64_t w) {
  return static_cast<double>(w >> 11) * 0x1.0p-53;
}

// Identifies one device's stream. Spacecraft and device ids are below 65536.
struct StreamKey {
  std::uint64_t run_seed = 0;
  std::uint32_t spacecraft = 0;
  std::uint32_t device = 0;
};

// The stream of one device. Copyable, stateless: draws are addressed, not consumed.
class RandomStream {
 public:
  RandomStream() = default;
  explicit RandomStream(StreamKey key);

  const StreamKey& key() const { return key_; }
  // The Philox block for (sample, block).
  Philox4x32 Block(std::uint64_t sample, std::uint32_t block) const;
  // Two uniforms in [0, 1) from block (sample, block).
  std::array<double, 2> Uniforms(std::uint64_t sample, std::uint32_t block) const;
  // Two independent standard normals from block (sample, block) (Box-Muller).
  std::array<double, 2> Normals(std::uint64_t sample, std::uint32_t block) const;
  // Standard normals n[0..count) of a sample: normal i comes from block i / 2.
  template <int N>
  void FillNormals(std::uint64_t sample, std::array<double, N>& out) const {
    for (int i = 0; i < N; i += 2) {
      const auto z = Normals(sample, static_cast<std::uint32_t>(i / 2));
      out[i] = z[0];
      if (i + 1 < N) out[i + 1] = z[1];
    }
  }

 private:
  StreamKey key_;
  std::uint32_t word3_ = 0;
};

}  // namespace fast::devices
