#include "fast/hydra/local_connectors.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>

#include "fast/hydra/ring.h"

namespace fast::hydra {
namespace {

constexpr std::size_t kMaxBlockBytes = std::size_t{1} << 30;

core::Status CheckSpec(const LinkSpec& spec) {
  if (spec.name.empty() || spec.name.size() > 200 || spec.name.find('/') != std::string::npos) {
    return core::Error{fmt::format("bad link name '{}'", spec.name)};
  }
  if (spec.max_message_bytes == 0 || spec.max_message_bytes > (1u << 26)) {
    return core::Error{
        fmt::format("link '{}': max_message_bytes {} out of range", spec.name, spec.max_message_bytes)};
  }
  if (spec.delivery == Delivery::kReliable && (spec.depth == 0 || spec.depth > (1u << 20))) {
    return core::Error{fmt::format("link '{}': depth {} out of range", spec.name, spec.depth)};
  }
  if (RingBlockBytes(spec.delivery, spec.depth, spec.max_message_bytes) > kMaxBlockBytes) {
    return core::Error{fmt::format("link '{}': ring would exceed 1 GiB", spec.name)};
  }
  return {};
}

// ---- inproc ----

struct InprocBlock {
  explicit InprocBlock(std::size_t n)
      : bytes(n), mem(static_cast<std::byte*>(::operator new (n, std::align_val_t{64}))) {}
  ~InprocBlock() { ::operator delete (mem, std::align_val_t{64}); }
  InprocBlock(const InprocBlock&) = delete;
  InprocBlock& operator=(const InprocBlock&) = delete;
  std::size_t bytes;
  std::byte* mem;
  std::atomic<bool> reader_attached{false};
};

class InprocRegistry {
 public:
  std::mutex mu;
  std::map<std::string, std::weak_ptr<InprocBlock>, std::less<>> links;
};

InprocRegistry& Registry() {
  static InprocRegistry r;
  return r;
}

class InprocWriter final : public LinkWriter {
 public:
  InprocWriter(std::shared_ptr<InprocBlock> b, std::string name, std::int64_t timeout)
      : block_(std::move(b)),
        ring_(block_->mem, RingSnapshot(block_->mem, block_->bytes).value()),
        name_(std::move(name)),
        timeout_(timeout) {}
  ~InprocWriter() override {
    ring_.CloseWriter();
    std::lock_guard lock(Registry().mu);
    auto it = Registry().links.find(name_);
    if (it != Registry().links.end() && it->second.lock() == block_) {
      Registry().links.erase(it);
    }
  }
  Transport transport() const override { return Transport::kInproc; }
  core::Status Send(std::span<const std::byte> m) override { return ring_.Push(m, timeout_); }

 private:
  std::shared_ptr<InprocBlock> block_;
  Ring ring_;
  std::string name_;
  std::int64_t timeout_;
};

class RingReader final : public LinkReader {
 public:
  RingReader(Transport t, void* mem, const RingGeometry& validated, WaitMode wait)
      : t_(t), ring_(mem, validated), wait_(wait) {}
  Transport transport() const override { return t_; }
  core::Result<std::size_t> TryReceive(std::span<std::byte> buf) override { return ring_.TryPop(buf); }
  core::Result<std::size_t> Receive(std::span<std::byte> buf, std::int64_t timeout_ns) override {
    return ring_.Pop(buf, timeout_ns, wait_);
  }
  bool WriterAlive() override { return !ring_.WriterClosed(); }

 protected:
  Transport t_;
  Ring ring_;
  WaitMode wait_;
};

class InprocReader final : public LinkReader {
 public:
  InprocReader(std::shared_ptr<InprocBlock> b, WaitMode wait)
      : block_(std::move(b)),
        reader_(Transport::kInproc, block_->mem, RingSnapshot(block_->mem, block_->bytes).value(), wait) {}
  ~InprocReader() override { block_->reader_attached = false; }
  Transport transport() const override { return Transport::kInproc; }
  core::Result<std::size_t> TryReceive(std::span<std::byte> buf) override { return reader_.TryReceive(buf); }
  core::Result<std::size_t> Receive(std::span<std::byte> buf, std::int64_t timeout_ns) override {
    return reader_.Receive(buf, timeout_ns);
  }
  bool WriterAlive() override { return reader_.WriterAlive(); }

 private:
  std::shared_ptr<InprocBlock> block_;
  RingReader reader_;
};

class InprocConnectorImpl final : public Connector {
 public:
  Transport transport() const override { return Transport::kInproc; }
  core::Result<std::unique_ptr<LinkWriter>> OpenWriter(const LinkSpec& spec) override {
    if (auto st = CheckSpec(spec); !st.ok()) {
      return st.error();
    }
    const std::size_t n = RingBlockBytes(spec.delivery, spec.depth, spec.max_message_bytes);
    std::lock_guard lock(Registry().mu);
    auto& slot = Registry().links[spec.name];
    if (!slot.expired()) {
      return core::Error{fmt::format("inproc link '{}' already has a writer", spec.name)};
    }
    auto block = std::make_shared<InprocBlock>(n);
    std::memset(block->mem, 0, n);
    RingInit(block->mem, n, spec.delivery, spec.depth, spec.max_message_bytes);
    slot = block;
    return std::unique_ptr<LinkWriter>(new InprocWriter(block, spec.name, spec.send_timeout_ns));
  }
  core::Result<std::unique_ptr<LinkReader>> OpenReader(const LinkSpec& spec, WaitMode wait) override {
    std::shared_ptr<InprocBlock> block;
    {
      std::lock_guard lock(Registry().mu);
      auto it = Registry().links.find(spec.name);
      if (it != Registry().links.end()) {
        block = it->second.lock();
      }
    }
    if (!block) {
      return core::Error{fmt::format("inproc link '{}' has no writer", spec.name)};
    }
    if (block->reader_attached.exchange(true)) {
      return core::Error{fmt::format("inproc link '{}' already has a reader", spec.name)};
    }
    return std::unique_ptr<LinkReader>(new InprocReader(std::move(block), wait));
  }
};

// ---- shm ----

class Mapping {
 public:
  Mapping(void* p, std::size_t n) : p_(p), n_(n) {}
  ~Mapping() {
    if (p_ != nullptr) {
      munmap(p_, n_);
    }
  }
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  void* get() const { return p_; }
  std::size_t size() const { return n_; }

 private:
  void* p_;
  std::size_t n_;
};

class ShmWriter final : public LinkWriter {
 public:
  ShmWriter(std::unique_ptr<Mapping> m, std::string object, std::int64_t timeout)
      : map_(std::move(m)),
        ring_(map_->get(), RingSnapshot(map_->get(), map_->size()).value()),
        object_(std::move(object)),
        timeout_(timeout) {}
  ~ShmWriter() override {
    ring_.CloseWriter();
    shm_unlink(object_.c_str());  // the reader may already have unlinked it; ENOENT is fine
  }
  Transport transport() const override { return Transport::kShm; }
  core::Status Send(std::span<const std::byte> m) override { return ring_.Push(m, timeout_); }

 private:
  std::unique_ptr<Mapping> map_;
  Ring ring_;
  std::string object_;
  std::int64_t timeout_;
};

class ShmReader final : public LinkReader {
 public:
  ShmReader(std::unique_ptr<Mapping> m, const RingGeometry& validated, WaitMode wait)
      : map_(std::move(m)), reader_(Transport::kShm, map_->get(), validated, wait) {}
  Transport transport() const override { return Transport::kShm; }
  core::Result<std::size_t> TryReceive(std::span<std::byte> buf) override { return reader_.TryReceive(buf); }
  core::Result<std::size_t> Receive(std::span<std::byte> buf, std::int64_t timeout_ns) override {
    return reader_.Receive(buf, timeout_ns);
  }
  bool WriterAlive() override { return reader_.WriterAlive(); }

 private:
  std::unique_ptr<Mapping> map_;
  RingReader reader_;
};

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) {
      close(fd_);
    }
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

class ShmConnectorImpl final : public Connector {
 public:
  Transport transport() const override { return Transport::kShm; }

  core::Result<std::unique_ptr<LinkWriter>> OpenWriter(const LinkSpec& spec) override {
    if (auto st = CheckSpec(spec); !st.ok()) {
      return st.error();
    }
    const std::string object = ShmObjectName(spec.name);
    const std::size_t n = RingBlockBytes(spec.delivery, spec.depth, spec.max_message_bytes);
    Fd fd(shm_open(object.c_str(), O_CREAT | O_EXCL | O_RDWR | O_CLOEXEC, 0600));
    if (fd.get() < 0) {
      return core::Error{fmt::format("shm_open {}: {}", object, std::strerror(errno))};
    }
    // Owner-only regardless of the umask.
    if (fchmod(fd.get(), 0600) != 0 || ftruncate(fd.get(), static_cast<off_t>(n)) != 0) {
      const int e = errno;
      shm_unlink(object.c_str());
      return core::Error{fmt::format("sizing {}: {}", object, std::strerror(e))};
    }
    void* p = mmap(nullptr, n, PROT_READ | PROT_WRITE, MAP_SHARED, fd.get(), 0);
    if (p == MAP_FAILED) {
      const int e = errno;
      shm_unlink(object.c_str());
      return core::Error{fmt::format("mmap {}: {}", object, std::strerror(e))};
    }
    RingInit(p, n, spec.delivery, spec.depth, spec.max_message_bytes);
    return std::unique_ptr<LinkWriter>(
        new ShmWriter(std::make_unique<Mapping>(p, n), object, spec.send_timeout_ns));
  }

  core::Result<std::unique_ptr<LinkReader>> OpenReader(const LinkSpec& spec, WaitMode wait) override {
    const std::string object = ShmObjectName(spec.name);
    Fd fd(shm_open(object.c_str(), O_RDWR | O_CLOEXEC, 0));
    if (fd.get() < 0) {
      return core::Error{fmt::format("shm_open {}: {}", object, std::strerror(errno))};
    }
    struct stat st {};
    if (fstat(fd.get(), &st) != 0) {
      return core::Error{fmt::format("fstat {}: {}", object, std::strerror(errno))};
    }
    if (st.st_uid != geteuid()) {
      return core::Error{
          fmt::format("{} is owned by uid {}, not by us (uid {})", object, st.st_uid, geteuid())};
    }
    if ((st.st_mode & 0777) != 0600) {
      return core::Error{
          fmt::format("{} has mode {:04o}, expected owner-only 0600", object, st.st_mode & 0777)};
    }
    const auto size = static_cast<std::size_t>(st.st_size);
    if (size < kRingHeaderBytes || size > kMaxBlockBytes) {
      return core::Error{
          fmt::format("{} is {} bytes, outside [{}, {}]", object, size, kRingHeaderBytes, kMaxBlockBytes)};
    }
    // Read the header through the descriptor: nothing is mapped until it checks out.
    RingGeometry g{};
    if (pread(fd.get(), &g, sizeof g, 0) != static_cast<ssize_t>(sizeof g)) {
      return core::Error{fmt::format("reading the header of {} failed", object)};
    }
    if (auto v = RingValidate(g, size); !v.ok()) {
      return core::Error{fmt::format("{}: {}", object, v.message())};
    }
    if (g.slot_bytes < spec.max_message_bytes || g.delivery != static_cast<std::uint32_t>(spec.delivery)) {
      return core::Error{fmt::format("{}: ring of {} byte slots ({}) does not match the link ({} bytes, {})",
                                     object, g.slot_bytes, ToString(static_cast<Delivery>(g.delivery)),
                                     spec.max_message_bytes, ToString(spec.delivery))};
    }
    void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd.get(), 0);
    if (p == MAP_FAILED) {
      return core::Error{fmt::format("mmap {}: {}", object, std::strerror(errno))};
    }
    auto map = std::make_unique<Mapping>(p, size);
    // Re-check the mapped header (it could have changed since pread) and keep that one copy.
    auto mapped = RingSnapshot(p, size);
    if (!mapped.ok()) {
      return core::Error{fmt::format("{}: {}", object, mapped.error().message)};
    }
    if (!(mapped.value() == g)) {
      return core::Error{fmt::format("{}: header changed while it was being opened", object)};
    }
    shm_unlink(object.c_str());  // both ends hold it mapped; no name is left behind if either dies
    return std::unique_ptr<LinkReader>(new ShmReader(std::move(map), mapped.value(), wait));
  }
};

}  // namespace

std::string ShmObjectName(std::string_view link_name) {
  return fmt::format("/fast-hydra-{}", link_name);
}

Connector& InprocConnector() {
  static InprocConnectorImpl c;
  return c;
}

Connector& ShmConnector() {
  static ShmConnectorImpl c;
  return c;
}

}  // namespace fast::hydra
