/* The flight-software HAL over a POSIX shared-memory reflective-memory block (fsw_hal.h).
 * Format version 1 (the system region; the simulator's src/fast/rmem/layout.h says the same):
 *   0x00 magic u32, 0x04 version u32, 0x08 layout hash u64, 0x10 size u32, 0x14 owner pid u32,
 *   0x18 run state u32, 0x1C fsw pid u32, 0x20 mailbox to_fsw u32, 0x24 from_fsw u32,
 *   0x28 slots u32, 0x2C slot bytes u32; 0x40 SCLK block (seq, sclk_ns i64 at +8, tick at +16);
 *   0x80 irq u32 (futex), 0x84 fsw_waiting u32; 0xC0 ack u32 (futex), 0xC4 sim_waiting u32,
 *   0xC8 fsw_overruns u32; 0x38 CDS offset u32, 0x3C CDS size u32 (0: none). Every register
 *   big-endian. The CDS region: fsw_hal.h. */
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
  kCdsOffset = 0x38,
  kCdsSize = 0x3C,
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
  kRunStopped = 2,
  kCdsSeq = 0,
  kCdsFlags = 4,
  kCdsBytes = 8,
  kCdsHash = 16,
  kCdsIrq = 24,
  kCdsHeader = 32,
  kCdsValid = 1,
  kCdsRestorePending = 2,
  kCdsMaxDepth = 4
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
  h->cds_offset = get32(hdr + kCdsOffset);
  h->cds_size = get32(hdr + kCdsSize);
  if (h->cds_size != 0 && (h->cds_offset % 64 != 0 || h->cds_size < 64 || h->cds_offset < kHeaderBytes ||
                           (uint64_t)h->cds_offset + h->cds_size > expected_size)) {
    munmap(p, expected_size);
    memset(h, 0, sizeof *h);
    return fail(err, err_len, -1, "reflective memory '%s': the CDS region runs past the block", name);
  }
  /* The counters go on from the block's (a block loaded from an image starts where it was): an
   * interrupt raised before we opened is still ours to handle. */
  h->last_irq = load_acq(h, kAck);
  h->overruns = load_acq(h, kFswOverruns);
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

static void cds_save(fsw_hal* h);

void fsw_ack(fsw_hal* h) {
  if (h->cds_state != NULL) cds_save(h);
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

/* ---- Critical data store ---- */

static uint32_t type_width(uint32_t type) {
  return type & 0xFu;
}

static int known_type(uint32_t t) {
  switch (t) {
    case FSW_CDS_U8:
    case FSW_CDS_I8:
    case FSW_CDS_U16:
    case FSW_CDS_I16:
    case FSW_CDS_U32:
    case FSW_CDS_I32:
    case FSW_CDS_F32:
    case FSW_CDS_U64:
    case FSW_CDS_I64:
    case FSW_CDS_F64:
    case FSW_CDS_STRUCT:
      return 1;
    default:
      return 0;
  }
}

/* Bytes of the stored form of fields[] starting at stored offset `pos` (elements aligned to their
 * width); the largest alignment is returned in *align. */
static uint32_t stored_end(const fsw_cds_field* f, uint32_t n, uint32_t pos, uint32_t* align) {
  uint32_t i, k;
  for (i = 0; i < n; ++i) {
    if (f[i].type == FSW_CDS_STRUCT) {
      for (k = 0; k < f[i].count; ++k) pos = stored_end(f[i].sub, f[i].nsub, pos, align);
    } else {
      const uint32_t w = type_width(f[i].type);
      pos = (pos + w - 1) / w * w + w * f[i].count;
      if (w > *align) *align = w;
    }
  }
  return pos;
}

/* Checks a description of a struct of `size` bytes; 0 or -1 with a message. */
static int check_fields(const fsw_cds_field* f, uint32_t n, uint32_t size, int depth, const char* within,
                        char* err, size_t err_len) {
  uint32_t i, end = 0, max_align = 1;
  if (depth > kCdsMaxDepth) {
    fail(err, err_len, -1, "fsw_cds_register: '%s': nested more than %d deep", within, kCdsMaxDepth);
    return -1;
  }
  if (n == 0 || f == NULL) {
    fail(err, err_len, -1, "fsw_cds_register: '%s': no members described", within);
    return -1;
  }
  for (i = 0; i < n; ++i) {
    const char* name = f[i].name != NULL ? f[i].name : "?";
    uint32_t w, align;
    if (!known_type(f[i].type)) {
      fail(err, err_len, -1, "fsw_cds_register: '%s.%s': unknown type 0x%" PRIx32, within, name, f[i].type);
      return -1;
    }
    if (f[i].count == 0) {
      fail(err, err_len, -1, "fsw_cds_register: '%s.%s': count 0", within, name);
      return -1;
    }
    if (f[i].type == FSW_CDS_STRUCT) {
      uint32_t sub_align = 1;
      if (f[i].sub == NULL || f[i].stride == 0) {
        fail(err, err_len, -1, "fsw_cds_register: '%s.%s': a struct member needs its description and size",
             within, name);
        return -1;
      }
      if (check_fields(f[i].sub, f[i].nsub, f[i].stride, depth + 1, name, err, err_len) != 0) return -1;
      (void)stored_end(f[i].sub, f[i].nsub, 0, &sub_align);
      w = f[i].stride;
      align = sub_align;
    } else {
      w = type_width(f[i].type);
      align = w;
    }
    if ((uint64_t)w * f[i].count > size || f[i].offset > size - w * f[i].count) {
      fail(err, err_len, -1,
           "fsw_cds_register: '%s.%s': bytes [%" PRIu32 ", %" PRIu64 ") run past the %" PRIu32 "-byte struct",
           within, name, f[i].offset, (uint64_t)f[i].offset + (uint64_t)w * f[i].count, size);
      return -1;
    }
    if (f[i].offset < end) {
      fail(err, err_len, -1,
           "fsw_cds_register: '%s.%s': at byte %" PRIu32
           ", before the end of the member "
           "listed before it (%" PRIu32 "): list members in order, without overlaps",
           within, name, f[i].offset, end);
      return -1;
    }
    if (f[i].offset - end >= align) {
      fail(err, err_len, -1,
           "fsw_cds_register: '%s': bytes [%" PRIu32 ", %" PRIu32
           ") before '%s' are not "
           "described (a member missing from the description?)",
           within, end, f[i].offset, name);
      return -1;
    }
    end = f[i].offset + w * f[i].count;
    if (align > max_align) max_align = align;
  }
  if (size - end >= max_align) {
    fail(err, err_len, -1,
         "fsw_cds_register: '%s': bytes [%" PRIu32 ", %" PRIu32
         ") at the end are not "
         "described (a member missing from the description?)",
         within, end, size);
    return -1;
  }
  return 0;
}

static uint64_t fnv(uint64_t x, const void* data, size_t n) {
  const uint8_t* p = (const uint8_t*)data;
  size_t i;
  for (i = 0; i < n; ++i) {
    x ^= p[i];
    x *= 0x100000001b3ull;
  }
  return x;
}

static uint64_t fnv_u32(uint64_t x, uint32_t v) {
  uint8_t b[4];
  put32(b, v);
  return fnv(x, b, 4);
}

static uint64_t hash_fields(uint64_t x, const fsw_cds_field* f, uint32_t n, int depth) {
  uint32_t i;
  x = fnv_u32(x, n);
  for (i = 0; i < n; ++i) {
    const char* name = f[i].name != NULL ? f[i].name : "";
    x = fnv(x, name, strlen(name) + 1);
    x = fnv_u32(x, f[i].type);
    x = fnv_u32(x, f[i].count);
    if (f[i].type == FSW_CDS_STRUCT && f[i].sub != NULL && depth < kCdsMaxDepth)
      x = hash_fields(x, f[i].sub, f[i].nsub, depth + 1);
  }
  return x;
}

uint64_t fsw_cds_description_hash(const fsw_cds_field* fields, uint32_t nfields) {
  return hash_fields(0xcbf29ce484222325ull, fields, nfields, 0);
}

uint32_t fsw_cds_stored_bytes(const fsw_cds_field* fields, uint32_t nfields) {
  uint32_t align = 1;
  if (fields == NULL || nfields == 0) return 0;
  return stored_end(fields, nfields, 0, &align);
}

int fsw_cds_register(fsw_hal* h, void* state, uint32_t state_size, const fsw_cds_field* fields,
                     uint32_t nfields, char* err, size_t err_len) {
  uint32_t bytes;
  if (h->cds_size == 0)
    return fail(err, err_len, -1, "fsw_cds_register: the interface has no CDS region (cds: in its file)");
  if (state == NULL || state_size == 0) return fail(err, err_len, -1, "fsw_cds_register: no state");
  if (check_fields(fields, nfields, state_size, 0, "state", err, err_len) != 0) return FSW_ERROR;
  bytes = fsw_cds_stored_bytes(fields, nfields);
  if (bytes > h->cds_size - kCdsHeader)
    return fail(err, err_len, -1,
                "fsw_cds_register: the state's stored form is %" PRIu32
                " bytes, the CDS region holds %" PRIu32,
                bytes, h->cds_size - kCdsHeader);
  h->cds_state = state;
  h->cds_fields = fields;
  h->cds_nfields = nfields;
  h->cds_bytes = bytes;
  h->cds_hash = fsw_cds_description_hash(fields, nfields);
  if (err != NULL && err_len > 0) err[0] = '\0';
  return FSW_OK;
}

/* The stored form is written and read in 32-bit big-endian words, atomically (the simulator may
 * copy the block while a save runs; the sequence word tells it to retry). Sub-word elements are
 * gathered into a word; 4- and 8-byte ones are word aligned in the stored form. */
typedef struct {
  fsw_hal* h;
  uint32_t at;  /* absolute offset of the stored form */
  uint32_t pos; /* bytes written */
  uint32_t acc; /* the word being gathered */
} cds_writer;

static void w_word(cds_writer* w, uint32_t v) {
  store_rlx(w->h, w->at + w->pos, v);
  w->pos += 4;
}
static void w_byte(cds_writer* w, uint8_t b) {
  w->acc |= (uint32_t)b << (24 - 8 * (w->pos & 3u));
  if ((w->pos & 3u) == 3u) {
    store_rlx(w->h, w->at + (w->pos & ~3u), w->acc);
    w->acc = 0;
  }
  ++w->pos;
}
static void w_align(cds_writer* w, uint32_t a) {
  while (w->pos % a != 0) w_byte(w, 0);
}

static void save_fields(cds_writer* w, const uint8_t* base, const fsw_cds_field* f, uint32_t n) {
  uint32_t i, k;
  for (i = 0; i < n; ++i) {
    const uint8_t* p = base + f[i].offset;
    switch (f[i].type) {
      case FSW_CDS_STRUCT:
        for (k = 0; k < f[i].count; ++k) save_fields(w, p + (size_t)k * f[i].stride, f[i].sub, f[i].nsub);
        break;
      case FSW_CDS_U8:
      case FSW_CDS_I8:
        for (k = 0; k < f[i].count; ++k) w_byte(w, p[k]);
        break;
      case FSW_CDS_U16:
      case FSW_CDS_I16:
        w_align(w, 2);
        for (k = 0; k < f[i].count; ++k) {
          uint16_t v;
          memcpy(&v, p + 2 * k, 2);
          w_byte(w, (uint8_t)(v >> 8));
          w_byte(w, (uint8_t)v);
        }
        break;
      case FSW_CDS_U32:
      case FSW_CDS_I32:
      case FSW_CDS_F32:
        w_align(w, 4);
        for (k = 0; k < f[i].count; ++k) {
          uint32_t v;
          memcpy(&v, p + 4 * k, 4);
          w_word(w, v);
        }
        break;
      default: /* 8-byte types */
        w_align(w, 8);
        for (k = 0; k < f[i].count; ++k) {
          uint64_t v;
          memcpy(&v, p + 8 * k, 8);
          w_word(w, (uint32_t)(v >> 32));
          w_word(w, (uint32_t)v);
        }
        break;
    }
  }
}

static void cds_save(fsw_hal* h) {
  const uint32_t r = h->cds_offset;
  const uint32_t s = load_rlx(h, r + kCdsSeq);
  cds_writer w;
  store_rlx(h, r + kCdsSeq, s + 1u); /* odd: being written */
  __atomic_thread_fence(__ATOMIC_RELEASE);
  store_rlx(h, r + kCdsFlags, kCdsValid);
  store_rlx(h, r + kCdsBytes, h->cds_bytes);
  store_rlx(h, r + kCdsBytes + 4, 0);
  store_rlx(h, r + kCdsHash, (uint32_t)(h->cds_hash >> 32));
  store_rlx(h, r + kCdsHash + 4, (uint32_t)h->cds_hash);
  store_rlx(h, r + kCdsIrq, h->last_irq);
  store_rlx(h, r + kCdsIrq + 4, 0);
  w.h = h;
  w.at = r + kCdsHeader;
  w.pos = 0;
  w.acc = 0;
  save_fields(&w, (const uint8_t*)h->cds_state, h->cds_fields, h->cds_nfields);
  if ((w.pos & 3u) != 0) store_rlx(h, w.at + (w.pos & ~3u), w.acc);
  store_rel(h, r + kCdsSeq, s + 2u);
}

typedef struct {
  const fsw_hal* h;
  uint32_t at, pos;
} cds_reader;

static uint32_t r_word(cds_reader* r) {
  const uint32_t v = load_rlx(r->h, r->at + r->pos);
  r->pos += 4;
  return v;
}
static uint8_t r_byte(cds_reader* r) {
  const uint32_t v = load_rlx(r->h, r->at + (r->pos & ~3u));
  const uint8_t b = (uint8_t)(v >> (24 - 8 * (r->pos & 3u)));
  ++r->pos;
  return b;
}
static void r_align(cds_reader* r, uint32_t a) {
  r->pos = (r->pos + a - 1) / a * a;
}

static void restore_fields(cds_reader* r, uint8_t* base, const fsw_cds_field* f, uint32_t n) {
  uint32_t i, k;
  for (i = 0; i < n; ++i) {
    uint8_t* p = base + f[i].offset;
    switch (f[i].type) {
      case FSW_CDS_STRUCT:
        for (k = 0; k < f[i].count; ++k) restore_fields(r, p + (size_t)k * f[i].stride, f[i].sub, f[i].nsub);
        break;
      case FSW_CDS_U8:
      case FSW_CDS_I8:
        for (k = 0; k < f[i].count; ++k) p[k] = r_byte(r);
        break;
      case FSW_CDS_U16:
      case FSW_CDS_I16:
        r_align(r, 2);
        for (k = 0; k < f[i].count; ++k) {
          const uint8_t hi = r_byte(r), lo = r_byte(r);
          const uint16_t v = (uint16_t)((unsigned)hi << 8 | lo);
          memcpy(p + 2 * k, &v, 2);
        }
        break;
      case FSW_CDS_U32:
      case FSW_CDS_I32:
      case FSW_CDS_F32:
        r_align(r, 4);
        for (k = 0; k < f[i].count; ++k) {
          const uint32_t v = r_word(r);
          memcpy(p + 4 * k, &v, 4);
        }
        break;
      default:
        r_align(r, 8);
        for (k = 0; k < f[i].count; ++k) {
          const uint64_t hi = r_word(r);
          const uint64_t v = hi << 32 | r_word(r);
          memcpy(p + 8 * k, &v, 8);
        }
        break;
    }
  }
}

int fsw_cds_restore(fsw_hal* h, char* err, size_t err_len) {
  const uint32_t r = h->cds_offset;
  uint32_t seq, flags, bytes;
  uint64_t hash;
  cds_reader rd;
  if (h->cds_state == NULL)
    return fail(err, err_len, -1, "fsw_cds_restore: no state registered (fsw_cds_register)");
  seq = load_acq(h, r + kCdsSeq);
  flags = load_rlx(h, r + kCdsFlags);
  if ((flags & kCdsRestorePending) == 0) {
    if (err != NULL && err_len > 0) err[0] = '\0';
    return FSW_EMPTY;
  }
  bytes = load_rlx(h, r + kCdsBytes);
  hash = (uint64_t)load_rlx(h, r + kCdsHash) << 32 | load_rlx(h, r + kCdsHash + 4);
  if ((seq & 1u) != 0 || (flags & kCdsValid) == 0)
    return fail(err, err_len, -1,
                "fsw_cds_restore: the CDS holds no complete state (sequence %" PRIu32 ", flags 0x%" PRIx32
                "): the image was taken while it was written",
                seq, flags);
  if (hash != h->cds_hash)
    return fail(err, err_len, -1,
                "fsw_cds_restore: description hash 0x%016" PRIx64 " (expected 0x%016" PRIx64
                "): the state was saved by another program or another version of it",
                hash, h->cds_hash);
  if (bytes != h->cds_bytes)
    return fail(err, err_len, -1,
                "fsw_cds_restore: the stored state is %" PRIu32 " bytes (expected %" PRIu32 ")", bytes,
                h->cds_bytes);
  rd.h = h;
  rd.at = r + kCdsHeader;
  rd.pos = 0;
  restore_fields(&rd, (uint8_t*)h->cds_state, h->cds_fields, h->cds_nfields);
  store_rel(h, r + kCdsFlags, flags & ~(uint32_t)kCdsRestorePending);
  if (err != NULL && err_len > 0) err[0] = '\0';
  return FSW_OK;
}
