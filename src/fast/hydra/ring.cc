#include "fast/hydra/ring.h"

#include <fmt/format.h>
#include <linux/futex.h>
#include <sched.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <new>

namespace fast::hydra {

struct Ring::Control {
  alignas(64) std::atomic<std::uint64_t> head;  // messages written; owned by the writer
  std::atomic<std::uint32_t> data_futex;        // bumped to wake a sleeping reader
  std::atomic<std::uint32_t> reader_waiting;
  alignas(64) std::atomic<std::uint64_t> tail;  // messages read; owned by the reader
  std::atomic<std::uint32_t> space_futex;       // bumped to wake a writer waiting for space
  std::atomic<std::uint32_t> writer_waiting;
  alignas(64) std::atomic<std::uint32_t> closed;
  std::atomic<std::uint64_t> seq;  // latest-value sequence lock: odd while a write is in progress
};
static_assert(sizeof(Ring::Control) == 192);
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(64 + sizeof(Ring::Control) == kRingHeaderBytes);

namespace {

constexpr std::size_t kSlotPrefix = 8;  // u32 length + u32 reserved

std::size_t Stride(std::uint32_t slot_bytes) {
  return (kSlotPrefix + slot_bytes + 63) / 64 * 64;
}

std::uint32_t SlotCount(Delivery delivery, std::uint32_t depth) {
  if (delivery == Delivery::kLatestValue) {
    return 1;
  }
  return std::bit_ceil(std::max<std::uint32_t>(depth, 2));
}

std::int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// FUTEX_WAIT without the PRIVATE flag: the word may be shared between processes.
void FutexWait(std::atomic<std::uint32_t>* word, std::uint32_t expected, std::int64_t timeout_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(timeout_ns % 1'000'000'000);
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAIT, expected, &ts, nullptr, 0);
}

void FutexWakeAll(std::atomic<std::uint32_t>* word) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAKE, INT32_MAX, nullptr, nullptr, 0);
}

#if defined(__SANITIZE_THREAD__)
// ThreadSanitizer does not model fences: use seq_cst accesses instead (slower, same guarantees).
constexpr auto kStoreOrder = std::memory_order_seq_cst;
constexpr auto kLoadOrder = std::memory_order_seq_cst;
constexpr auto kFlagOrder = std::memory_order_seq_cst;
inline void StoreLoadFence() {}
#else
constexpr auto kStoreOrder = std::memory_order_release;
constexpr auto kLoadOrder = std::memory_order_acquire;
constexpr auto kFlagOrder = std::memory_order_relaxed;
// Orders a preceding store before a following load (Dekker pairing of the wake-up flags).
inline void StoreLoadFence() {
  std::atomic_thread_fence(std::memory_order_seq_cst);
}
#endif

inline void CpuRelax() {
#if defined(__x86_64__)
  __builtin_ia32_pause();
#endif
}

}  // namespace

std::size_t RingBlockBytes(Delivery delivery, std::uint32_t depth, std::uint32_t slot_bytes) {
  return kRingHeaderBytes + SlotCount(delivery, depth) * Stride(slot_bytes);
}

void RingInit(void* block, std::size_t bytes, Delivery delivery, std::uint32_t depth,
              std::uint32_t slot_bytes) {
  FAST_CHECK(bytes == RingBlockBytes(delivery, depth, slot_bytes), "ring block size");
  std::memset(block, 0, kRingHeaderBytes);
  auto* base = static_cast<std::byte*>(block);
  new (base + 64) Ring::Control{};
  auto* g = new (base) RingGeometry{};
  g->version = kRingVersion;
  g->delivery = static_cast<std::uint32_t>(delivery);
  g->total_bytes = bytes;
  g->slot_count = SlotCount(delivery, depth);
  g->slot_bytes = slot_bytes;
  g->creator_pid = static_cast<std::uint32_t>(getpid());
  // The magic goes last so a reader never sees a half-initialised block as valid.
  std::atomic_ref<std::uint64_t>(g->magic).store(kRingMagic, std::memory_order_release);
}

core::Status RingValidate(const RingGeometry& g, std::size_t actual_bytes) {
  if (g.magic != kRingMagic) {
    return core::Error{fmt::format("bad magic 0x{:016x} (expected 0x{:016x})", g.magic, kRingMagic)};
  }
  if (g.version != kRingVersion) {
    return core::Error{fmt::format("layout version {} (expected {})", g.version, kRingVersion)};
  }
  if (g.total_bytes != actual_bytes) {
    return core::Error{fmt::format("header says {} bytes but the block has {}", g.total_bytes, actual_bytes)};
  }
  if (g.delivery > 1 || g.slot_bytes == 0 || g.slot_bytes > (1u << 26) || g.slot_count == 0 ||
      !std::has_single_bit(g.slot_count) || (g.delivery == 1 && g.slot_count != 1) ||
      g.slot_count > (1u << 20)) {
    return core::Error{
        fmt::format("inconsistent geometry: {} slots of {} bytes", g.slot_count, g.slot_bytes)};
  }
  const std::size_t want = kRingHeaderBytes + static_cast<std::size_t>(g.slot_count) * Stride(g.slot_bytes);
  if (want != actual_bytes) {
    return core::Error{fmt::format("geometry needs {} bytes but the block has {}", want, actual_bytes)};
  }
  return {};
}

core::Result<RingGeometry> RingSnapshot(const void* block, std::size_t bytes) {
  if (bytes < kRingHeaderBytes) {
    return core::Error{fmt::format("block of {} bytes has no room for a header", bytes)};
  }
  RingGeometry g{};
  std::memcpy(&g, block, sizeof g);
  if (auto st = RingValidate(g, bytes); !st.ok()) {
    return st.error();
  }
  return g;
}

Ring::Ring(void* block, const RingGeometry& validated)
    : geometry_(validated),
      control_(reinterpret_cast<Control*>(static_cast<std::byte*>(block) + 64)),
      slots_(static_cast<std::byte*>(block) + kRingHeaderBytes),
      stride_(Stride(validated.slot_bytes)),
      mask_(validated.slot_count - 1),
      slot_bytes_(validated.slot_bytes),
      latest_(validated.delivery == static_cast<std::uint32_t>(Delivery::kLatestValue)) {}

std::byte* Ring::SlotAt(std::uint64_t index) const {
  return slots_ + (index & mask_) * stride_;
}

core::Status Ring::Push(std::span<const std::byte> message, std::int64_t timeout_ns) {
  const std::uint32_t cap = slot_bytes_;
  if (message.empty() || message.size() > cap) {
    return core::Error{fmt::format("message of {} bytes does not fit a {} byte slot", message.size(), cap)};
  }
  const auto len = static_cast<std::uint32_t>(message.size());
  if (latest_) {
    // Odd while writing; the acquire half of the RMW keeps the copy from moving above it.
    const std::uint64_t s = control_->seq.fetch_add(1, std::memory_order_acq_rel);
    std::byte* slot = SlotAt(0);
    std::memcpy(slot, &len, 4);
    std::memcpy(slot + kSlotPrefix, message.data(), len);
    control_->seq.store(s + 2, std::memory_order_seq_cst);
  } else {
    const std::uint64_t head = control_->head.load(std::memory_order_relaxed);
    if (head - control_->tail.load(std::memory_order_acquire) > mask_) {
      // Full: spin briefly, then sleep until the reader frees a slot or the timeout passes.
      const std::int64_t deadline = NowNs() + timeout_ns;
      for (int spin = 0;; ++spin) {
        if (head - control_->tail.load(std::memory_order_acquire) <= mask_) {
          break;
        }
        if (spin < 256) {
          CpuRelax();
          continue;
        }
        const std::int64_t left = deadline - NowNs();
        if (left <= 0) {
          return core::Error{
              fmt::format("ring full for {} ms: the reader is not draining", timeout_ns / 1000000)};
        }
        control_->writer_waiting.store(1, std::memory_order_seq_cst);
        StoreLoadFence();
        const std::uint32_t f = control_->space_futex.load(std::memory_order_seq_cst);
        if (head - control_->tail.load(std::memory_order_seq_cst) <= mask_) {
          control_->writer_waiting.store(0, std::memory_order_relaxed);
          break;
        }
        FutexWait(&control_->space_futex, f, std::min<std::int64_t>(left, 10'000'000));
        control_->writer_waiting.store(0, std::memory_order_relaxed);
      }
    }
    std::byte* slot = SlotAt(head);
    std::memcpy(slot, &len, 4);
    std::memcpy(slot + kSlotPrefix, message.data(), len);
    control_->head.store(head + 1, kStoreOrder);
  }
  // Dekker pairing with Pop: the reader stores reader_waiting then loads head, we store head then
  // load reader_waiting, each with a store-load fence between, so one side sees the other.
  StoreLoadFence();
  if (control_->reader_waiting.load(kFlagOrder) != 0) {
    control_->data_futex.fetch_add(1, std::memory_order_seq_cst);
    FutexWakeAll(&control_->data_futex);
  }
  return {};
}

void Ring::CloseWriter() {
  control_->closed.store(1, std::memory_order_seq_cst);
  control_->data_futex.fetch_add(1, std::memory_order_seq_cst);
  FutexWakeAll(&control_->data_futex);
}

bool Ring::WriterClosed() const {
  return control_->closed.load(std::memory_order_acquire) != 0;
}

core::Result<std::size_t> Ring::TryPop(std::span<std::byte> buf) {
  const std::uint32_t cap = slot_bytes_;
  if (buf.size() < cap) {
    return core::Error{
        fmt::format("receive buffer of {} bytes is smaller than the {} byte slot", buf.size(), cap)};
  }
  if (latest_) {
    for (;;) {
      const std::uint64_t s1 = control_->seq.load(std::memory_order_acquire);
      if (s1 == last_seen_seq_) {
        return std::size_t{0};
      }
      if (s1 & 1u) {
        CpuRelax();
        continue;
      }
      const std::byte* slot = SlotAt(0);
      std::uint32_t len = 0;
      std::memcpy(&len, slot, 4);
      const std::uint32_t n = std::min(len, cap);
      std::memcpy(buf.data(), slot + kSlotPrefix, n);
      // The release half of this RMW keeps the copy from moving below the re-check.
      if (control_->seq.fetch_add(0, std::memory_order_acq_rel) != s1) {
        continue;  // torn: the writer was busy
      }
      last_seen_seq_ = s1;
      if (len == 0 || len > cap) {
        return core::Error{fmt::format("corrupt slot length {}", len)};
      }
      return std::size_t{len};
    }
  }
  const std::uint64_t tail = control_->tail.load(std::memory_order_relaxed);
  if (control_->head.load(kLoadOrder) == tail) {
    return std::size_t{0};
  }
  const std::byte* slot = SlotAt(tail);
  std::uint32_t len = 0;
  std::memcpy(&len, slot, 4);
  if (len == 0 || len > cap) {
    control_->tail.store(tail + 1, std::memory_order_release);
    return core::Error{fmt::format("corrupt slot length {}", len)};
  }
  std::memcpy(buf.data(), slot + kSlotPrefix, len);
  control_->tail.store(tail + 1, kStoreOrder);
  StoreLoadFence();
  if (control_->writer_waiting.load(kFlagOrder) != 0) {
    control_->space_futex.fetch_add(1, std::memory_order_seq_cst);
    FutexWakeAll(&control_->space_futex);
  }
  return std::size_t{len};
}

core::Result<std::size_t> Ring::Pop(std::span<std::byte> buf, std::int64_t timeout_ns, WaitMode wait) {
  auto r = TryPop(buf);
  if (!r.ok() || *r > 0) {
    return r;
  }
  const std::int64_t deadline = NowNs() + timeout_ns;
  if (wait == WaitMode::kBusyPoll) {
    for (std::uint32_t i = 1;; ++i) {
      r = TryPop(buf);
      if (!r.ok() || *r > 0) {
        return r;
      }
      if ((i & 1023u) == 0 && NowNs() >= deadline) {
        return std::size_t{0};
      }
    }
  }
  for (;;) {
    control_->reader_waiting.store(1, std::memory_order_seq_cst);
    StoreLoadFence();
    const std::uint32_t f = control_->data_futex.load(std::memory_order_seq_cst);
    r = TryPop(buf);
    if (!r.ok() || *r > 0 || WriterClosed()) {
      control_->reader_waiting.store(0, std::memory_order_relaxed);
      return r;
    }
    const std::int64_t left = deadline - NowNs();
    if (left <= 0) {
      control_->reader_waiting.store(0, std::memory_order_relaxed);
      return std::size_t{0};
    }
    FutexWait(&control_->data_futex, f, left);
  }
}

}  // namespace fast::hydra
