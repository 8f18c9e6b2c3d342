// A lock-free single-producer single-consumer ring of fixed-size slots laid out in one memory
// block (heap for inproc, POSIX shared memory for shm), with an optional latest-value slot
// (sequence lock) and futex-based blocking waits that work across processes.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fast/core/error.h"
#include "fast/hydra/connector.h"

namespace fast::hydra {

inline constexpr std::uint64_t kRingMagic = 0x474E495241594846ull;  // "FHYARING"
inline constexpr std::uint32_t kRingVersion = 1;

// Fixed geometry written by the creator and validated by whoever attaches.
struct RingGeometry {
  std::uint64_t magic = 0;
  std::uint32_t version = 0;
  std::uint32_t delivery = 0;  // Delivery
  std::uint64_t total_bytes = 0;
  std::uint32_t slot_count = 0;  // power of two; 1 for latest-value
  std::uint32_t slot_bytes = 0;  // payload capacity of a slot
  std::uint32_t creator_pid = 0;
  std::uint32_t reserved = 0;
  friend bool operator==(const RingGeometry&, const RingGeometry&) = default;
};
static_assert(sizeof(RingGeometry) == 40);

inline constexpr std::size_t kRingHeaderBytes = 256;

// Bytes of a block holding `slot_count` (rounded up to a power of two) slots of `slot_bytes`.
std::size_t RingBlockBytes(Delivery delivery, std::uint32_t depth, std::uint32_t slot_bytes);

// Initialises a zeroed block of RingBlockBytes() bytes.
void RingInit(void* block, std::size_t bytes, Delivery delivery, std::uint32_t depth,
              std::uint32_t slot_bytes);

// Checks a geometry read from an untrusted block against the block's real size.
core::Status RingValidate(const RingGeometry& g, std::size_t actual_bytes);
// Copies the header of a mapped block once and validates the copy; the Ring then uses only the copy.
core::Result<RingGeometry> RingSnapshot(const void* block, std::size_t bytes);

// One end of a ring over an attached block. The writer end is used by one thread, the reader end
// by one thread; the two may live in different processes.
class Ring {
 public:
  // `validated` is the block's geometry as returned by RingSnapshot; it is never re-read from the
  // block, which the other process could rewrite.
  Ring(void* block, const RingGeometry& validated);
  const RingGeometry& geometry() const { return geometry_; }
  std::uint32_t slot_bytes() const { return slot_bytes_; }

  // Writer side.
  core::Status Push(std::span<const std::byte> message, std::int64_t timeout_ns);
  void CloseWriter();  // readers see WriterClosed() after draining

  // Reader side. Returns 0 when empty.
  core::Result<std::size_t> TryPop(std::span<std::byte> buf);
  core::Result<std::size_t> Pop(std::span<std::byte> buf, std::int64_t timeout_ns, WaitMode wait);
  bool WriterClosed() const;

  struct Control;  // the shared atomics (ring.cc)

 private:
  std::byte* SlotAt(std::uint64_t index) const;

  RingGeometry geometry_;
  Control* control_;
  std::byte* slots_;
  std::size_t stride_;
  std::uint64_t mask_;
  // Geometry is read once, after validation: the other process could rewrite the shared header.
  std::uint32_t slot_bytes_;
  bool latest_;
  std::uint64_t last_seen_seq_ = 0;  // latest-value reader
};

}  // namespace fast::hydra
