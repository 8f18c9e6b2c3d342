#include "fast/rmem/memory.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/futex.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace fast::rmem {
namespace {

#if defined(__SANITIZE_THREAD__)
constexpr auto kAcquire = std::memory_order_seq_cst;
constexpr auto kRelease = std::memory_order_seq_cst;
#else
constexpr auto kAcquire = std::memory_order_acquire;
constexpr auto kRelease = std::memory_order_release;
#endif

// Big-endian 32-bit word in shared memory, accessed atomically.
std::atomic_ref<std::uint32_t> Word(std::uint8_t* base, std::uint32_t offset) {
  return std::atomic_ref<std::uint32_t>(*reinterpret_cast<std::uint32_t*>(base + offset));
}
std::uint32_t ToBe(std::uint32_t v) {
  if constexpr (std::endian::native == std::endian::little) return __builtin_bswap32(v);
  return v;
}
std::uint32_t LoadWord(std::uint8_t* base, std::uint32_t offset, std::memory_order o) {
  return ToBe(Word(base, offset).load(o));
}
void StoreWord(std::uint8_t* base, std::uint32_t offset, std::uint32_t v, std::memory_order o) {
  Word(base, offset).store(ToBe(v), o);
}

std::int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Shared (not PRIVATE) futex: the word is in a mapping shared between processes. `raw` is the word
// as it lies in memory (big-endian bytes), which is what the kernel compares.
void FutexWait(std::uint8_t* base, std::uint32_t offset, std::uint32_t raw, std::int64_t timeout_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(timeout_ns % 1'000'000'000);
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(base + offset), FUTEX_WAIT, raw, &ts, nullptr, 0);
}
void FutexWake(std::uint8_t* base, std::uint32_t offset) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(base + offset), FUTEX_WAKE, INT32_MAX, nullptr, nullptr,
          0);
}

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Process start time (clock ticks since boot, /proc/PID/stat field 22); 0 when unknown.
std::uint64_t StartTime(pid_t pid) {
  std::ifstream in(fmt::format("/proc/{}/stat", pid));
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto rp = s.rfind(')');
  if (rp == std::string::npos) return 0;
  std::size_t pos = rp + 2;  // field 3 onwards
  for (int field = 3; field < 22; ++field) {
    pos = s.find(' ', pos);
    if (pos == std::string::npos) return 0;
    ++pos;
  }
  return std::strtoull(s.c_str() + pos, nullptr, 10);
}

bool Alive(pid_t pid, std::uint64_t start) {
  if (pid <= 0) return false;
  if (kill(pid, 0) != 0 && errno != EPERM) return false;
  const std::uint64_t now = StartTime(pid);
  return start == 0 || now == 0 || now == start;  // a different start time: the pid was reused
}

bool IsNameChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

std::string Who(const std::string& name) {
  return fmt::format("reflective memory '{}'", name);
}

// The checks of an existing block, in the documented order, reading its header through `fd`.
core::Status CheckExisting(int fd, const std::string& name, const Layout* layout, std::uint8_t* header) {
  struct stat st {};
  if (fstat(fd, &st) != 0) return core::Error{fmt::format("{}: fstat: {}", Who(name), std::strerror(errno))};
  if (st.st_uid != geteuid())
    return core::Error{fmt::format("{}: owned by uid {} (expected {})", Who(name), st.st_uid, geteuid())};
  if ((st.st_mode & 0777) != 0600)
    return core::Error{fmt::format("{}: mode {:04o} (expected 0600)", Who(name), st.st_mode & 0777)};
  if (layout != nullptr && static_cast<std::uint64_t>(st.st_size) != layout->size)
    return core::Error{fmt::format("{}: size {} bytes (expected {})", Who(name), st.st_size, layout->size)};
  if (st.st_size < static_cast<off_t>(off::kVehicle))
    return core::Error{
        fmt::format("{}: size {} bytes (expected at least {})", Who(name), st.st_size, off::kVehicle)};
  if (pread(fd, header, off::kVehicle, 0) != static_cast<ssize_t>(off::kVehicle))
    return core::Error{fmt::format("{}: cannot read the header", Who(name))};
  const std::uint32_t magic = LoadBe32(header + off::kMagic);
  if (magic != kMagic)
    return core::Error{fmt::format("{}: bad magic {:#010x} (expected {:#010x})", Who(name), magic, kMagic)};
  const std::uint32_t version = LoadBe32(header + off::kVersion);
  if (version != kVersion)
    return core::Error{fmt::format("{}: version {} (expected {})", Who(name), version, kVersion)};
  if (layout == nullptr) return {};
  const std::uint32_t size = LoadBe32(header + off::kSize);
  if (size != layout->size)
    return core::Error{fmt::format("{}: header size {} bytes (expected {})", Who(name), size, layout->size)};
  const std::uint64_t hash = LoadBe64(header + off::kLayoutHash);
  if (hash != layout->Hash())
    return core::Error{
        fmt::format("{}: layout hash {:#018x} (expected {:#018x}): built from another interface file",
                    Who(name), hash, layout->Hash())};
  return {};
}

std::int64_t SaturatingRound(double x, double lo, double hi) {
  if (std::isnan(x)) return 0;
  if (x <= lo) return static_cast<std::int64_t>(lo);
  if (x >= hi) return static_cast<std::int64_t>(hi);
  return std::llround(x);
}

}  // namespace

core::Result<std::string> BlockName(std::string_view run_id, std::string_view spacecraft) {
  for (auto [part, what] : {std::pair{run_id, "run id"}, std::pair{spacecraft, "spacecraft name"}}) {
    if (part.empty() || part.size() > 64 || !std::all_of(part.begin(), part.end(), IsNameChar))
      return core::Error{
          fmt::format("reflective memory: {} '{}' must be 1 to 64 characters of [A-Za-z0-9_-]", what, part)};
  }
  return fmt::format("/fast.{}.{}.rmem", run_id, spacecraft);
}

std::vector<StaleBlock> ReclaimStaleBlocks() {
  std::vector<StaleBlock> removed;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string file = e.path().filename().string();
    if (file.size() < 10 || file.rfind("fast.", 0) != 0 || !file.ends_with(".rmem")) continue;
    const std::string name = "/" + file;
    // O_NOFOLLOW and no O_CREAT: only an existing object, never through a link.
    Fd fd(shm_open(name.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW, 0));
    if (fd.get() < 0) continue;
    std::uint8_t header[off::kVehicle] = {};
    // Ours: this uid, owner-only, our magic and version (a block being created has no magic yet).
    if (!CheckExisting(fd.get(), name, nullptr, header).ok()) continue;
    const auto pid = static_cast<pid_t>(LoadBe32(header + off::kOwnerPid));
    const std::uint64_t start = LoadBe64(header + off::kOwnerStart);
    if (pid <= 0 || Alive(pid, start)) continue;
    // The same object still has the name (not replaced since it was read): then unlink it.
    struct stat a {
    }, b{};
    if (fstat(fd.get(), &a) != 0 || stat(e.path().c_str(), &b) != 0 || a.st_ino != b.st_ino) continue;
    if (shm_unlink(name.c_str()) == 0) removed.push_back({name, static_cast<int>(pid)});
  }
  return removed;
}

ReflectiveMemory::ReflectiveMemory(Layout layout, std::string name, std::uint8_t* base, std::size_t bytes,
                                   bool creator)
    : layout_(std::move(layout)), name_(std::move(name)), base_(base), bytes_(bytes), creator_(creator) {}

ReflectiveMemory::~ReflectiveMemory() {
  if (creator_) {
    Stop();
    shm_unlink(name_.c_str());
  }
  munmap(base_, bytes_);
}

core::Result<std::unique_ptr<ReflectiveMemory>> ReflectiveMemory::Create(const Layout& layout,
                                                                         const std::string& name,
                                                                         std::string* report) {
  if (report != nullptr) report->clear();
  if (auto s = layout.Validate(); !s.ok()) return s.error();
  if (name.size() < 2 || name[0] != '/' || name.find('/', 1) != std::string::npos || name.size() > 250)
    return core::Error{fmt::format("{}: a name is '/' then up to 249 characters without '/'", Who(name))};
  // Blocks of runs killed before this one (kill -9 runs no destructor) go first.
  const std::vector<StaleBlock> reclaimed = ReclaimStaleBlocks();
  int fd = shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR | O_CLOEXEC, 0600);
  if (fd < 0 && errno == EEXIST) {
    // Somebody's block: refuse a live owner's, clean up a dead run's.
    Fd old(shm_open(name.c_str(), O_RDWR | O_CLOEXEC, 0));
    if (old.get() < 0) return core::Error{fmt::format("{}: shm_open: {}", Who(name), std::strerror(errno))};
    std::uint8_t header[off::kVehicle] = {};
    if (auto s = CheckExisting(old.get(), name, nullptr, header); !s.ok())
      return core::Error{fmt::format("{}; not removed", s.message())};
    const auto pid = static_cast<pid_t>(LoadBe32(header + off::kOwnerPid));
    const std::uint64_t start = LoadBe64(header + off::kOwnerStart);
    if (Alive(pid, start)) return core::Error{fmt::format("{}: in use by live process {}", Who(name), pid)};
    shm_unlink(name.c_str());
    if (report != nullptr)
      *report = fmt::format("{}: removed a stale block of dead process {}", Who(name), pid);
    fd = shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR | O_CLOEXEC, 0600);
  }
  if (fd < 0) return core::Error{fmt::format("{}: shm_open: {}", Who(name), std::strerror(errno))};
  Fd guard(fd);
  if (report != nullptr)
    for (const auto& r : reclaimed)
      if (r.name == name)
        *report = fmt::format("{}: removed a stale block of dead process {}", Who(name), r.owner_pid);
  // Owner-only whatever the umask.
  if (fchmod(fd, 0600) != 0 || ftruncate(fd, static_cast<off_t>(layout.size)) != 0) {
    const int e = errno;
    shm_unlink(name.c_str());
    return core::Error{fmt::format("{}: sizing: {}", Who(name), std::strerror(e))};
  }
  void* p = mmap(nullptr, layout.size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (p == MAP_FAILED) {
    const int e = errno;
    shm_unlink(name.c_str());
    return core::Error{fmt::format("{}: mmap: {}", Who(name), std::strerror(e))};
  }
  auto* b = static_cast<std::uint8_t*>(p);
  // Pid first: a block is never without a live owner's pid for longer than these few stores.
  StoreBe32(b + off::kOwnerPid, static_cast<std::uint32_t>(getpid()));
  StoreBe64(b + off::kOwnerStart, StartTime(getpid()));
  StoreBe64(b + off::kLayoutHash, layout.Hash());
  StoreBe32(b + off::kSize, layout.size);
  StoreBe32(b + off::kVersion, kVersion);
  StoreBe32(b + off::kRunState, static_cast<std::uint32_t>(RunState::kCreating));
  StoreBe32(b + off::kMboxToFsw, layout.mailboxes.to_fsw_offset);
  StoreBe32(b + off::kMboxFromFsw, layout.mailboxes.from_fsw_offset);
  StoreBe32(b + off::kMboxSlots, layout.mailboxes.slots);
  StoreBe32(b + off::kMboxSlotBytes, layout.mailboxes.slot_bytes);
  StoreBe32(b + off::kCdsOffset, layout.cds.offset);
  StoreBe32(b + off::kCdsSize, layout.cds.size);
  std::atomic_thread_fence(std::memory_order_release);
  StoreWord(b, off::kMagic, kMagic, kRelease);  // last: a reader seeing the magic sees the rest
  return std::unique_ptr<ReflectiveMemory>(new ReflectiveMemory(layout, name, b, layout.size, true));
}

core::Result<std::unique_ptr<ReflectiveMemory>> ReflectiveMemory::Open(const Layout& layout,
                                                                       const std::string& name) {
  Fd fd(shm_open(name.c_str(), O_RDWR | O_CLOEXEC, 0));
  if (fd.get() < 0) return core::Error{fmt::format("{}: shm_open: {}", Who(name), std::strerror(errno))};
  std::uint8_t header[off::kVehicle] = {};
  if (auto s = CheckExisting(fd.get(), name, &layout, header); !s.ok()) return s.error();
  void* p = mmap(nullptr, layout.size, PROT_READ | PROT_WRITE, MAP_SHARED, fd.get(), 0);
  if (p == MAP_FAILED) return core::Error{fmt::format("{}: mmap: {}", Who(name), std::strerror(errno))};
  return std::unique_ptr<ReflectiveMemory>(
      new ReflectiveMemory(layout, name, static_cast<std::uint8_t*>(p), layout.size, false));
}

void ReflectiveMemory::SetRunState(RunState s) {
  StoreWord(base_, off::kRunState, static_cast<std::uint32_t>(s), kRelease);
}

RunState ReflectiveMemory::run_state() const {
  return static_cast<RunState>(LoadWord(base_, off::kRunState, kAcquire));
}

void ReflectiveMemory::Stop() {
  SetRunState(RunState::kStopped);
  RaiseInterrupt();
}

void ReflectiveMemory::SetSclk(std::int64_t sclk_ns, std::int64_t tick) {
  std::uint8_t img[24] = {};
  StoreBe64(img + 8, static_cast<std::uint64_t>(sclk_ns));
  StoreBe64(img + 16, static_cast<std::uint64_t>(tick));
  Block b;
  b.offset = off::kSclkBlock;
  b.size = 24;
  Write(b, img);
}

std::uint32_t ReflectiveMemory::RaiseInterrupt() {
  const std::uint32_t n = LoadWord(base_, off::kIrq, std::memory_order_relaxed) + 1;
  StoreWord(base_, off::kIrq, n, kRelease);
  // Dekker pairing with the HAL: it sets fsw_waiting, then re-reads irq before sleeping.
  std::atomic_thread_fence(std::memory_order_seq_cst);
  if (LoadWord(base_, off::kFswWaiting, std::memory_order_relaxed) != 0) FutexWake(base_, off::kIrq);
  return n;
}

std::uint32_t ReflectiveMemory::interrupts() const {
  return LoadWord(base_, off::kIrq, kAcquire);
}
std::uint32_t ReflectiveMemory::acknowledged() const {
  return LoadWord(base_, off::kAck, kAcquire);
}
std::uint32_t ReflectiveMemory::fsw_pid() const {
  return LoadWord(base_, off::kFswPid, kAcquire);
}
std::uint32_t ReflectiveMemory::fsw_overruns() const {
  return LoadWord(base_, off::kFswOverruns, kAcquire);
}

bool ReflectiveMemory::WaitAck(std::uint32_t irq, std::int64_t timeout_ns, WaitMode mode) const {
  // Wrapping comparison: acknowledged - irq in [0, 2^31) means irq or later was acknowledged.
  auto done = [&](std::uint32_t ack) { return static_cast<std::int32_t>(ack - irq) >= 0; };
  const std::int64_t deadline = NowNs() + timeout_ns;
  if (mode == WaitMode::kSpin) {
    for (;;) {
      if (done(acknowledged())) return true;
      for (int i = 0; i < 64; ++i) {
        CpuRelax();
        if (done(acknowledged())) return true;
      }
      if (NowNs() >= deadline) return false;
    }
  }
  for (;;) {
    const std::uint32_t raw = Word(base_, off::kAck).load(kAcquire);
    if (done(ToBe(raw))) return true;
    const std::int64_t left = deadline - NowNs();
    if (left <= 0) return false;
    StoreWord(base_, off::kSimWaiting, 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_seq_cst);
    if (Word(base_, off::kAck).load(kAcquire) == raw) FutexWait(base_, off::kAck, raw, left);
    StoreWord(base_, off::kSimWaiting, 0, std::memory_order_relaxed);
  }
}

void ReflectiveMemory::Write(const Block& b, const std::uint8_t* payload) {
  const std::uint32_t s = LoadWord(base_, b.offset, std::memory_order_relaxed);
  StoreWord(base_, b.offset, s + 1, std::memory_order_relaxed);  // odd: being written
  std::atomic_thread_fence(std::memory_order_release);
  for (std::uint32_t i = kBlockHeaderBytes; i + 4 <= b.size; i += 4) {
    std::uint32_t w;
    std::memcpy(&w, payload + i, 4);  // already big-endian bytes
    Word(base_, b.offset + i).store(w, std::memory_order_relaxed);
  }
  StoreWord(base_, b.offset, s + 2, kRelease);
}

int ReflectiveMemory::Read(const Block& b, std::uint8_t* out) const {
  for (int retries = 0;; ++retries) {
    const std::uint32_t s0 = LoadWord(base_, b.offset, kAcquire);
    if ((s0 & 1) == 0) {
      for (std::uint32_t i = kBlockHeaderBytes; i + 4 <= b.size; i += 4) {
        const std::uint32_t w = Word(base_, b.offset + i).load(std::memory_order_relaxed);
        std::memcpy(out + i, &w, 4);
      }
      std::atomic_thread_fence(std::memory_order_acquire);
      const std::uint32_t s1 = LoadWord(base_, b.offset, std::memory_order_relaxed);
      if (s0 == s1) {
        StoreBe32(out, s0);
        StoreBe32(out + 4, 0);
        return retries;
      }
    }
    CpuRelax();
  }
}

bool ReflectiveMemory::PushToFsw(const MailboxMessage& m) {
  const Mailboxes& mb = layout_.mailboxes;
  if (mb.slots == 0 || m.size > mb.slot_bytes) return false;
  const std::uint32_t ring = mb.to_fsw_offset;
  const std::uint32_t head = LoadWord(base_, ring + kMboxHeadOffset, std::memory_order_relaxed);
  const std::uint32_t tail = LoadWord(base_, ring + kMboxTailOffset, kAcquire);
  if (head - tail >= mb.slots) return false;
  std::uint8_t* slot = base_ + ring + kMboxSlotsOffset + (head % mb.slots) * mb.stride();
  StoreBe32(slot + 0, m.from);
  StoreBe32(slot + 4, m.to);
  StoreBe64(slot + 8, static_cast<std::uint64_t>(m.sclk_ns));
  StoreBe32(slot + 16, m.size);
  StoreBe32(slot + 20, 0);
  StoreBe64(slot + 24, static_cast<std::uint64_t>(m.rx_sclk_ns));
  if (m.size > 0) std::memcpy(slot + kSlotHeaderBytes, m.data, m.size);
  StoreWord(base_, ring + kMboxHeadOffset, head + 1, kRelease);
  return true;
}

bool ReflectiveMemory::PopFromFsw(MailboxMessage* m, std::uint8_t* buf) {
  const Mailboxes& mb = layout_.mailboxes;
  if (mb.slots == 0) return false;
  const std::uint32_t ring = mb.from_fsw_offset;
  const std::uint32_t tail = LoadWord(base_, ring + kMboxTailOffset, std::memory_order_relaxed);
  const std::uint32_t head = LoadWord(base_, ring + kMboxHeadOffset, kAcquire);
  if (head == tail) return false;
  const std::uint8_t* slot = base_ + ring + kMboxSlotsOffset + (tail % mb.slots) * mb.stride();
  m->from = LoadBe32(slot + 0);
  m->to = LoadBe32(slot + 4);
  m->sclk_ns = static_cast<std::int64_t>(LoadBe64(slot + 8));
  m->rx_sclk_ns = static_cast<std::int64_t>(LoadBe64(slot + 24));
  // The size comes from the other process: never trust it past the slot.
  m->size = std::min(LoadBe32(slot + 16), mb.slot_bytes);
  std::memcpy(buf, slot + kSlotHeaderBytes, m->size);
  m->data = buf;
  StoreWord(base_, ring + kMboxTailOffset, tail + 1, kRelease);
  return true;
}

namespace {

// Copies [offset, offset + size) word by word; when `locked`, under the sequence lock at offset
// (bounded: a writer that died mid-write leaves it odd, and the copy is then what is there).
void CopyWords(std::uint8_t* base, std::uint32_t offset, std::uint32_t size, std::uint8_t* out, bool locked) {
  for (int attempt = 0;; ++attempt) {
    const std::uint32_t s0 = locked ? LoadWord(base, offset, kAcquire) : 0;
    for (std::uint32_t i = 0; i + 4 <= size; i += 4) {
      const std::uint32_t w = Word(base, offset + i).load(std::memory_order_relaxed);
      std::memcpy(out + offset + i, &w, 4);
    }
    if (!locked) return;
    std::atomic_thread_fence(std::memory_order_acquire);
    const std::uint32_t s1 = LoadWord(base, offset, std::memory_order_relaxed);
    if ((s0 == s1 && s0 % 2 == 0) || attempt >= 100000) return;
    CpuRelax();
  }
}

CdsHeader CdsAt(const std::uint8_t* r) {
  CdsHeader c;
  c.seq = LoadBe32(r + cds::kSeq);
  c.flags = LoadBe32(r + cds::kFlags);
  c.bytes = LoadBe32(r + cds::kBytes);
  c.description_hash = LoadBe64(r + cds::kHash);
  c.irq = LoadBe32(r + cds::kIrq);
  return c;
}

}  // namespace

std::vector<std::uint8_t> ReflectiveMemory::SaveImage() const {
  std::vector<std::uint8_t> img(layout_.size, 0);
  std::uint8_t* out = img.data();
  CopyWords(base_, 0, layout_.size, out, false);
  CopyWords(base_, off::kSclkBlock, 24, out, true);
  for (const Block& b : layout_.blocks) CopyWords(base_, b.offset, b.size, out, true);
  if (layout_.cds.present()) CopyWords(base_, layout_.cds.offset, layout_.cds.size, out, true);
  for (std::uint32_t o : {off::kMagic, off::kVersion, off::kOwnerPid, off::kOwnerStart, off::kOwnerStart + 4,
                          off::kRunState, off::kFswPid, off::kFswWaiting, off::kSimWaiting})
    StoreBe32(out + o, 0);
  return img;
}

core::Status ReflectiveMemory::LoadImage(std::span<const std::uint8_t> image) {
  if (image.size() != layout_.size)
    return core::Error{
        fmt::format("{}: image of {} bytes (expected {})", Who(name_), image.size(), layout_.size)};
  const std::uint64_t hash = LoadBe64(image.data() + off::kLayoutHash);
  if (hash != layout_.Hash())
    return core::Error{
        fmt::format("{}: image layout hash {:#018x} (expected {:#018x}): taken from another interface",
                    Who(name_), hash, layout_.Hash())};
  if (const std::uint32_t pid = fsw_pid(); pid != 0)
    return core::Error{fmt::format("{}: flight software (pid {}) has opened the block: load the image first",
                                   Who(name_), pid)};
  const std::uint8_t* in = image.data();
  auto copy = [&](std::uint32_t offset, std::uint32_t size) {
    for (std::uint32_t i = 0; i + 4 <= size; i += 4) {
      std::uint32_t w;
      std::memcpy(&w, in + offset + i, 4);
      Word(base_, offset + i).store(w, std::memory_order_relaxed);
    }
  };
  copy(off::kSclkBlock, 24);
  copy(off::kIrq, 4);
  copy(off::kAck, 4);
  copy(off::kFswOverruns, 4);
  copy(off::kVehicle, layout_.size - off::kVehicle);
  if (layout_.cds.present()) {
    const std::uint32_t flags = LoadWord(base_, layout_.cds.offset + cds::kFlags, std::memory_order_relaxed);
    // Pending only when there is a state to take; a cold start otherwise.
    const std::uint32_t next =
        (flags & cds::kValid) != 0 ? flags | cds::kRestorePending : flags & ~cds::kRestorePending;
    StoreWord(base_, layout_.cds.offset + cds::kFlags, next, std::memory_order_relaxed);
  }
  std::atomic_thread_fence(std::memory_order_seq_cst);
  return {};
}

BlockCounters ReflectiveMemory::counters() const {
  BlockCounters c;
  c.interrupts = interrupts();
  c.acknowledged = acknowledged();
  c.fsw_overruns = fsw_overruns();
  std::uint8_t img[24];
  Block b;
  b.offset = off::kSclkBlock;
  b.size = 24;
  Read(b, img);
  c.sclk_ns = static_cast<std::int64_t>(LoadBe64(img + 8));
  c.sclk_tick = static_cast<std::int64_t>(LoadBe64(img + 16));
  return c;
}

CdsHeader ReflectiveMemory::cds() const {
  if (!layout_.cds.present()) return {};
  std::uint8_t h[cds::kHeaderBytes];
  for (std::uint32_t i = 0; i < cds::kHeaderBytes; i += 4) {
    const std::uint32_t w = Word(base_, layout_.cds.offset + i).load(kAcquire);
    std::memcpy(h + i, &w, 4);
  }
  return CdsAt(h);
}

CdsHeader ReflectiveMemory::CdsOf(const Layout& layout, std::span<const std::uint8_t> image) {
  if (!layout.cds.present() || image.size() < std::uint64_t{layout.cds.offset} + layout.cds.size) return {};
  return CdsAt(image.data() + layout.cds.offset);
}

void ReflectiveMemory::WriteU32(std::uint32_t offset, std::uint32_t v) {
  FAST_CHECK(offset % 4 == 0 && offset + 4 <= bytes_, "register offset out of range");
  StoreWord(base_, offset, v, kRelease);
}
std::uint32_t ReflectiveMemory::ReadU32(std::uint32_t offset) const {
  FAST_CHECK(offset % 4 == 0 && offset + 4 <= bytes_, "register offset out of range");
  return LoadWord(base_, offset, kAcquire);
}

void EncodeField(std::uint8_t* img, const Field& f, double v) {
  std::uint8_t* p = img + f.offset;
  const double x = f.lsb > 0 ? v / f.lsb : v;
  switch (f.type) {
    case FieldType::kF64:
      StoreBe64(p, std::bit_cast<std::uint64_t>(v));
      break;
    case FieldType::kF32:
      StoreBe32(p, std::bit_cast<std::uint32_t>(static_cast<float>(v)));
      break;
    case FieldType::kU32:
      StoreBe32(p, static_cast<std::uint32_t>(SaturatingRound(x, 0, 4294967295.0)));
      break;
    case FieldType::kI32:
      StoreBe32(p, static_cast<std::uint32_t>(
                       static_cast<std::int32_t>(SaturatingRound(x, -2147483648.0, 2147483647.0))));
      break;
    case FieldType::kU64:
      StoreBe64(p, static_cast<std::uint64_t>(SaturatingRound(x, 0, 9.2233720368547748e18 - 1024)));
      break;
    case FieldType::kI64:
      StoreBe64(p, static_cast<std::uint64_t>(
                       SaturatingRound(x, -9.2233720368547758e18, 9.2233720368547748e18 - 1024)));
      break;
  }
}

void EncodeFieldInt(std::uint8_t* img, const Field& f, std::int64_t v) {
  std::uint8_t* p = img + f.offset;
  switch (f.type) {
    case FieldType::kU32:
      StoreBe32(p, static_cast<std::uint32_t>(v));
      break;
    case FieldType::kI32:
      StoreBe32(p, static_cast<std::uint32_t>(static_cast<std::int32_t>(v)));
      break;
    case FieldType::kU64:
    case FieldType::kI64:
      StoreBe64(p, static_cast<std::uint64_t>(v));
      break;
    default:
      EncodeField(img, f, static_cast<double>(v));
      break;
  }
}

std::int64_t DecodeFieldInt(const std::uint8_t* img, const Field& f) {
  const std::uint8_t* p = img + f.offset;
  switch (f.type) {
    case FieldType::kU32:
      return LoadBe32(p);
    case FieldType::kI32:
      return static_cast<std::int32_t>(LoadBe32(p));
    case FieldType::kU64:
    case FieldType::kI64:
      return static_cast<std::int64_t>(LoadBe64(p));
    default:
      return std::llround(DecodeField(img, f));
  }
}

double DecodeField(const std::uint8_t* img, const Field& f) {
  const std::uint8_t* p = img + f.offset;
  switch (f.type) {
    case FieldType::kF64:
      return std::bit_cast<double>(LoadBe64(p));
    case FieldType::kF32:
      return static_cast<double>(std::bit_cast<float>(LoadBe32(p)));
    default: {
      const auto raw =
          static_cast<double>(f.type == FieldType::kU64 ? static_cast<double>(LoadBe64(p))
                                                        : static_cast<double>(DecodeFieldInt(img, f)));
      return f.lsb > 0 ? raw * f.lsb : raw;
    }
  }
}

}  // namespace fast::rmem
