/* The flight-software HAL over a POSIX shared-memory reflective-memory block (fsw_hal.h).
 * Format version 1 (the system region; the simulator's src/fast/rmem/layout.h says the same):
 *   0x00 magic u32, 0x04 version u32, 0x08 layout hash u64, 0x10 size u32, 0x14 owner pid u32,
 *   0x18 run state u32, 0x1C fsw pid u32, 0x20 mailbox to_fsw u32, 0x24 from_fsw u32,
 *   0x28 slots u32, 0x2C slot bytes u32; 0x40 SCLK block (seq, sclk_ns i64 at +8, tick at +16);
 *   0x80 irq u32 (futex), 0x84 fsw_waiting u32; 0xC0 ack u32 (futex), 0xC4 sim_waiting u32,
 *   0xC8 fsw_overruns u32. Every register big-endian. */
#define _GNU_SOURCE
#include "fsw_hal.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <linux/futex.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

enum {
  kMagic = 0x00,
  kVersion = 0x04,
  kLayoutHash = 0x08,
  kSize = 0x10,
  kRunState = 0x18,
  kFswPid = 0x1C,
  kMboxToFsw = 0x20,
  kMboxFromFsw = 0x24,
  kMboxSlots = 0x28,
  kMboxSlotBytes = 0x2C,
  kSclkBlock = 0x40,
  kIrq = 0x80,
  kFswWaiting = 0x84,
  kAck = 0xC0,
  kSimWaiting = 0xC4,
  kFswOverruns = 0xC8,
  kHeaderBytes = 0x100,
  kBlockHeader = 8,
  kMboxHead = 0,
  kMboxTail = 64,
  kMboxSlotsAt = 128,
  kSlotHeader = 32, /* from, to, sclk_ns, size, reserved, rx_sclk_ns */
  kRunStopped = 2
};

static uint32_t be32(uint32_t v) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
  return v;
#else
  return __builtin_bswap32(v);
#endif
}

static uint32_t get32(const uint8_t* p) {
  return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}
static uint64_t get64(const uint8_t* p) {
  return (uint64_t)get32(p) << 32 | get32(p + 4);
}
static void put32(uint8_t* p, uint32_t v) {
  p[0] = (uint8_t)(v >> 24);
  p[1] = (uint8_t)(v >> 16);
  p[2] = (uint8_t)(v >> 8);
  p[3] = (uint8_t)v;
}
static void put64(uint8_t* p, uint64_t v) {
  put32(p, (uint32_t)(v >> 32));
  put32(p + 4, (uint32_t)v);
}

static uint32_t* word(const fsw_hal* h, uint32_t offset) {
  return (uint32_t*)(void*)(h->base + offset);
}
/* Atomic 32-bit accesses of big-endian registers (a 32-bit PowerPC has no 64-bit atomics: every
 * shared word is 32 bits). */
static uint32_t load_acq(const fsw_hal* h, uint32_t offset) {
  return be32(__atomic_load_n(word(h, offset), __ATOMIC_ACQUIRE));
}
static uint32_t load_rlx(const fsw_hal* h, uint32_t offset) {
  return be32(__atomic_load_n(word(h, offset), __ATOMIC_RELAXED));
}
static void store_rel(fsw_hal* h, uint32_t offset, uint32_t v) {
  __atomic_store_n(word(h, offset), be32(v), __ATOMIC_RELEASE);
}
static void store_rlx(fsw_hal* h, uint32_t offset, uint32_t v) {
  __atomic_store_n(word(h, offset), be32(v), __ATOMIC_RELAXED);
}

static void cpu_relax(void) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__powerpc__)
  __asm__ __volatile__("or 27,27,27" ::: "memory");
#endif
}

static int64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void futex_wait(fsw_hal* h, uint32_t offset, uint32_t raw, int64_t timeout_ns) {
  struct timespec ts;
  ts.tv_sec = (time_t)(timeout_ns / 1000000000);
  ts.tv_nsec = (long)(timeout_ns % 1000000000);
  syscall(SYS_futex, word(h, offset), FUTEX_WAIT, raw, timeout_ns >= 0 ? &ts : NULL, NULL, 0);
}
static void futex_wake(fsw_hal* h, uint32_t offset) {
  syscall(SYS_futex, word(h, offset), FUTEX_WAKE, 0x7fffffff, NULL, NULL, 0);
}

static int fail(char* err, size_t n, int fd, const char* fmt_, ...) __attribute__((format(printf, 4, 5)));
static int fail(char* err, size_t n, int fd, const char* fmt_, ...) {
  if (err != NULL && n > 0) {
    va_list ap;
    va_start(ap, fmt_);
    vsnprintf(err, n, fmt_, ap);
    va_end(ap);
  }
  if (fd >= 0) close(fd);
  return FSW_ERROR;
}

int fsw_open(fsw_hal* h, const char* name, uint64_t layout_hash, uint32_t expected_size, char* err,
             size_t err_len) {
  struct stat st;
  uint8_t hdr[kHeaderBytes];
  uint32_t v;
  uint64_t hash;
  void* p;
  int fd;
  memset(h, 0, sizeof *h);
  fd = shm_open(name, O_RDWR | O_CLOEXEC, 0);
  if (fd < 0) return fail(err, err_len, -1, "reflective memory '%s': shm_open: %s", name, strerror(errno));
  if (fstat(fd, &st) != 0)
    return fail(err, err_len, fd, "reflective memory '%s': fstat: %s", name, strerror(errno));
  if (st.st_uid != geteuid())
    return fail(err, err_len, fd, "reflective memory '%s': owned by uid %u (expected %u)", name,
                (unsigned)st.st_uid, (unsigned)geteuid());
  if ((st.st_mode & 0777) != 0600)
    return fail(err, err_len, fd, "reflective memory '%s': mode %04o (expected 0600)", name,
                (unsigned)(st.st_mode & 0777));
  if ((uint64_t)st.st_size != expected_size)
    return fail(err, err_len, fd, "reflective memory '%s': size %lld bytes (expected %" PRIu32 ")", name,
                (long long)st.st_size, expected_size);
  if (expected_size < kHeaderBytes || pread(fd, hdr, sizeof hdr, 0) != (ssize_t)sizeof hdr)
    return fail(err, err_len, fd, "reflective memory '%s': cannot read the header", name);
  v = get32(hdr + kMagic);
  if (v != FSW_RMEM_MAGIC)
    return fail(err, err_len, fd,
                "reflective memory '%s': bad magic 0x%08" PRIx32 " (expected 0x%08" PRIx32 ")", name, v,
                (uint32_t)FSW_RMEM_MAGIC);
  v = get32(hdr + kVersion);
  if (v != FSW_RMEM_VERSION)
    return fail(err, err_len, fd, "reflective memory '%s': version %" PRIu32 " (expected %" PRIu32 ")", name,
                v, (uint32_t)FSW_RMEM_VERSION);
  v = get32(hdr + kSize);
  if (v != expected_size)
    return fail(err, err_len, fd,
                "reflective memory '%s': header size %" PRIu32 " bytes (expected %" PRIu32 ")", name, v,
                expected_size);
  hash = get64(hdr + kLayoutHash);
  if (hash != layout_hash)
    return fail(err, err_len, fd,
                "reflective memory '%s': layout hash 0x%016" PRIx64 " (expected 0x%016" PRIx64
                "): built from another interface file",
                name, hash, layout_hash);
  p = mmap(NULL, expected_size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (p == MAP_FAILED)
    return fail(err, err_len, fd, "reflective memory '%s': mmap: %s", name, strerror(errno));
  close(fd);
  h->base = (uint8_t*)p;
  h->size = expected_size;
  /* The mailbox geometry is covered by the layout hash; bound it by the block anyway. */
  h->mbox_to_fsw = get32(hdr + kMboxToFsw);
  h->mbox_from_fsw = get32(hdr + kMboxFromFsw);
  h->mbox_slots = get32(hdr + kMboxSlots);
  h->mbox_slot_bytes = get32(hdr + kMboxSlotBytes);
  h->mbox_stride = kSlotHeader + (h->mbox_slot_bytes + 7u) / 8u * 8u;
  if (h->mbox_slots > 4096 || h->mbox_slot_bytes > 65536 ||
      (h->mbox_slots != 0 &&
       ((uint64_t)h->mbox_to_fsw + kMboxSlotsAt + (uint64_t)h->mbox_slots * h->mbox_stride > expected_size ||
        (uint64_t)h->mbox_from_fsw + kMboxSlotsAt + (uint64_t)h->mbox_slots * h->mbox_stride >
            expected_size))) {
    munmap(p, expected_size);
    memset(h, 0, sizeof *h);
    return fail(err, err_len, -1, "reflective memory '%s': mailboxes run past the block", name);
  }
  /* An interrupt raised before we opened is still ours to handle. */
  h->last_irq = load_acq(h, kAck);
  store_rel(h, kFswPid, (uint32_t)getpid());
  if (err != NULL && err_len > 0) err[0] = '\0';
  return FSW_OK;
}

void fsw_close(fsw_hal* h) {
  if (h->base != NULL) {
    munmap(h->base, h->size);
    h->base = NULL;
  }
}

void fsw_set_spin(fsw_hal* h, int spin) {
  h->spin = spin;
}

int fsw_wait_interrupt(fsw_hal* h, int64_t timeout_ns, uint32_t* irq) {
  const int64_t deadline = timeout_ns > 0 ? now_ns() + timeout_ns : 0;
  for (;;) {
    const uint32_t raw = __atomic_load_n(word(h, kIrq), __ATOMIC_ACQUIRE);
    const uint32_t n = be32(raw);
    int64_t left;
    if (load_acq(h, kRunState) == kRunStopped) return FSW_STOP;
    if (n != h->last_irq) {
      const uint32_t missed = n - h->last_irq - 1u;
      if (missed != 0) {
        h->overruns += missed;
        store_rel(h, kFswOverruns, h->overruns);
      }
      h->last_irq = n;
      if (irq != NULL) *irq = n;
      return FSW_OK;
    }
    if (timeout_ns == 0) return FSW_TIMEOUT;
    left = timeout_ns < 0 ? -1 : deadline - now_ns();
    if (timeout_ns > 0 && left <= 0) return FSW_TIMEOUT;
    if (h->spin) {
      int i;
      for (i = 0; i < 64; ++i) cpu_relax();
      continue;
    }
    /* Dekker pairing with the simulator: flag, fence, re-check, sleep. */
    store_rlx(h, kFswWaiting, 1);
    __atomic_thread_fence(__ATOMIC_SEQ_CST);
    if (__atomic_load_n(word(h, kIrq), __ATOMIC_ACQUIRE) == raw && load_acq(h, kRunState) != kRunStopped)
      futex_wait(h, kIrq, raw, left);
    store_rlx(h, kFswWaiting, 0);
  }
}

void fsw_ack(fsw_hal* h) {
  store_rel(h, kAck, h->last_irq);
  __atomic_thread_fence(__ATOMIC_SEQ_CST);
  if (load_rlx(h, kSimWaiting) != 0) futex_wake(h, kAck);
}

int fsw_read_block(const fsw_hal* h, uint32_t offset, uint32_t size, void* image) {
  uint8_t* out = (uint8_t*)image;
  int retries = 0;
  for (;; ++retries) {
    const uint32_t s0 = load_acq(h, offset);
    if ((s0 & 1u) == 0) {
      uint32_t i, s1;
      for (i = kBlockHeader; i + 4 <= size; i += 4) {
        const uint32_t w = __atomic_load_n(word(h, offset + i), __ATOMIC_RELAXED);
        memcpy(out + i, &w, 4);
      }
      __atomic_thread_fence(__ATOMIC_ACQUIRE);
      s1 = load_rlx(h, offset);
      if (s0 == s1) {
        put32(out, s0);
        put32(out + 4, 0);
        return retries;
      }
    }
    cpu_relax();
  }
}

void fsw_write_block(fsw_hal* h, uint32_t offset, uint32_t size, const void* image) {
  const uint8_t* in = (const uint8_t*)image;
  const uint32_t s = load_rlx(h, offset);
  uint32_t i;
  store_rlx(h, offset, s + 1u);
  __atomic_thread_fence(__ATOMIC_RELEASE);
  for (i = kBlockHeader; i + 4 <= size; i += 4) {
    uint32_t w;
    memcpy(&w, in + i, 4);
    __atomic_store_n(word(h, offset + i), w, __ATOMIC_RELAXED);
  }
  store_rel(h, offset, s + 2u);
}

int64_t fsw_sclk_ns(const fsw_hal* h) {
  uint8_t img[24];
  fsw_read_block(h, kSclkBlock, sizeof img, img);
  return (int64_t)get64(img + 8);
}

int64_t fsw_sclk_tick(const fsw_hal* h) {
  uint8_t img[24];
  fsw_read_block(h, kSclkBlock, sizeof img, img);
  return (int64_t)get64(img + 16);
}

int fsw_isc_send(fsw_hal* h, uint32_t to, const void* data, uint32_t size) {
  const uint32_t ring = h->mbox_from_fsw;
  uint32_t head, tail;
  uint8_t* slot;
  if (h->mbox_slots == 0 || size > h->mbox_slot_bytes) return FSW_TOO_BIG;
  head = load_rlx(h, ring + kMboxHead);
  tail = load_acq(h, ring + kMboxTail);
  if (head - tail >= h->mbox_slots) return FSW_FULL;
  slot = h->base + ring + kMboxSlotsAt + (head % h->mbox_slots) * h->mbox_stride;
  put32(slot + 0, 0); /* from: the simulator fills in this spacecraft's id */
  put32(slot + 4, to);
  put64(slot + 8, (uint64_t)fsw_sclk_ns(h));
  put32(slot + 16, size);
  put32(slot + 20, 0);
  put64(slot + 24, 0);
  if (size > 0) memcpy(slot + kSlotHeader, data, size);
  store_rel(h, ring + kMboxHead, head + 1u);
  return FSW_OK;
}

int fsw_isc_receive(fsw_hal* h, uint32_t* from, int64_t* sclk_ns, void* buf, uint32_t cap, uint32_t* size) {
  return fsw_isc_receive_at(h, from, sclk_ns, NULL, buf, cap, size);
}

int fsw_isc_receive_at(fsw_hal* h, uint32_t* from, int64_t* sclk_ns, int64_t* rx_sclk_ns, void* buf,
                       uint32_t cap, uint32_t* size) {
  const uint32_t ring = h->mbox_to_fsw;
  uint32_t head, tail, n;
  const uint8_t* slot;
  if (h->mbox_slots == 0) return FSW_EMPTY;
  tail = load_rlx(h, ring + kMboxTail);
  head = load_acq(h, ring + kMboxHead);
  if (head == tail) return FSW_EMPTY;
  slot = h->base + ring + kMboxSlotsAt + (tail % h->mbox_slots) * h->mbox_stride;
  n = get32(slot + 16);
  if (n > h->mbox_slot_bytes) n = h->mbox_slot_bytes; /* never trust the other side past the slot */
  if (n > cap) return FSW_TOO_BIG;
  if (from != NULL) *from = get32(slot + 0);
  if (sclk_ns != NULL) *sclk_ns = (int64_t)get64(slot + 8);
  if (rx_sclk_ns != NULL) *rx_sclk_ns = (int64_t)get64(slot + 24);
  if (n > 0) memcpy(buf, slot + kSlotHeader, n);
  if (size != NULL) *size = n;
  store_rel(h, ring + kMboxTail, tail + 1u);
  return FSW_OK;
}

uint32_t fsw_read_u32(const fsw_hal* h, uint32_t offset) {
  return load_acq(h, offset);
}

void fsw_write_u32(fsw_hal* h, uint32_t offset, uint32_t value) {
  store_rel(h, offset, value);
}
