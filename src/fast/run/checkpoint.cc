#include "fast/run/checkpoint.h"

#include <elf.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <link.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <span>
#include <sstream>
#include <system_error>

#include "fast/hydra/crc32c.h"
#include "fast/telemetry/telemetry.h"

namespace fast::run {

namespace fs = std::filesystem;

namespace {

std::uint32_t Crc(std::span<const std::uint8_t> b) {
  return hydra::Crc32c(std::as_bytes(b));
}

std::string Hex(std::span<const std::uint8_t> b) {
  std::string s;
  for (std::uint8_t x : b) s += fmt::format("{:02x}", x);
  return s;
}

// The NT_GNU_BUILD_ID note of the main program, if it has one.
int FindBuildId(dl_phdr_info* info, std::size_t, void* out) {
  if (info->dlpi_name != nullptr && info->dlpi_name[0] != '\0') return 0;  // the main program is ""
  for (int i = 0; i < info->dlpi_phnum; ++i) {
    const auto& ph = info->dlpi_phdr[i];
    if (ph.p_type != PT_NOTE) continue;
    const auto* p = reinterpret_cast<const std::uint8_t*>(info->dlpi_addr + ph.p_vaddr);
    std::size_t at = 0;
    while (at + sizeof(ElfW(Nhdr)) <= ph.p_memsz) {
      ElfW(Nhdr) n;
      std::memcpy(&n, p + at, sizeof n);
      const std::size_t name_at = at + sizeof n;
      const std::size_t desc_at = name_at + ((n.n_namesz + 3) & ~3u);
      if (n.n_type == NT_GNU_BUILD_ID && n.n_namesz == 4 && std::memcmp(p + name_at, "GNU", 4) == 0) {
        *static_cast<std::string*>(out) = Hex({p + desc_at, n.n_descsz});
        return 1;
      }
      at = desc_at + ((n.n_descsz + 3) & ~3u);
    }
  }
  return 0;
}

core::Result<std::vector<std::uint8_t>> Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::Error{fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))};
  std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return core::Error{fmt::format("{}: cannot read", path.string())};
  return b;
}

core::Status SyncDirectory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return core::Error{fmt::format("{}: cannot open: {}", dir.string(), std::strerror(errno))};
  const int r = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  if (r != 0) return core::Error{fmt::format("{}: cannot sync: {}", dir.string(), std::strerror(e))};
  return {};
}

core::Status WriteAll(int fd, const std::uint8_t* p, std::size_t n, const fs::path& path) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return core::Error{fmt::format("{}: cannot write: {}", path.string(), std::strerror(errno))};
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return {};
}

// The header's bytes, its CRC over everything before the CRC field.
std::vector<std::uint8_t> EncodeHeader(const CheckpointHeader& h) {
  core::StateWriter w;
  w.PutBytes(kCheckpointMagic, 8);
  w.Put(h.version);
  w.Put(h.byte_order);
  w.Put<std::uint32_t>(kCheckpointHeaderBytes);
  w.PutBytes(h.scenario_hash.data(), 32);
  char id[64] = {};
  std::memcpy(id, h.build_id.data(), std::min<std::size_t>(64, h.build_id.size()));
  w.PutBytes(id, 64);
  w.Put(h.time.ns);
  w.Put(h.journal_bytes);
  w.Put(h.payload_bytes);
  w.Put(h.payload_crc);
  auto b = std::move(w.bytes());
  b.resize(kCheckpointHeaderBytes - 4, 0);
  const std::uint32_t crc = Crc(b);
  b.resize(kCheckpointHeaderBytes);
  std::memcpy(b.data() + kCheckpointHeaderBytes - 4, &crc, 4);
  return b;
}

constexpr std::uint32_t kChunkMagic = 0x4B4E4843;  // "CHNK"
constexpr std::size_t kChunkHeaderBytes = 16;      // magic, CRC of the payload, payload length

}  // namespace

const std::string& BuildId() {
  static const std::string id = [] {
    std::string s;
    dl_iterate_phdr(FindBuildId, &s);
    if (!s.empty()) return s;
    auto exe = Slurp("/proc/self/exe");
    if (!exe.ok()) return std::string("unknown");
    return telemetry::Sha256Hex({reinterpret_cast<const char*>(exe->data()), exe->size()}).substr(0, 40);
  }();
  return id;
}

std::array<std::uint8_t, 32> ScenarioHash(const std::string& resolved_text,
                                          const std::vector<std::string>& vehicle_files) {
  telemetry::Sha256 h;
  h.Update(resolved_text);
  for (const auto& f : vehicle_files) {
    h.Update(f);
    auto b = Slurp(f);
    if (b.ok()) h.Update({reinterpret_cast<const char*>(b->data()), b->size()});
  }
  const std::string hex = h.HexDigest();
  std::array<std::uint8_t, 32> out{};
  for (std::size_t i = 0; i < 32; ++i)
    out[i] = static_cast<std::uint8_t>(std::stoi(hex.substr(2 * i, 2), nullptr, 16));
  return out;
}

std::string CheckpointName(core::SimTime t) {
  return fmt::format("t{:013d}ms.ckpt", t.ns / 1'000'000);
}

fs::path CheckpointPath(const fs::path& checkpoints, core::SimTime t, const std::string& process) {
  if (process.empty()) return checkpoints / CheckpointName(t);
  return checkpoints / fs::path(CheckpointName(t)).stem() / (process + ".ckpt");
}

fs::path JournalPath(const fs::path& checkpoints, const std::string& process) {
  return checkpoints / (process.empty() ? std::string("journal.bin") : process + ".journal");
}

fs::path JournalOf(const fs::path& checkpoint, const std::string& process) {
  return process.empty() ? JournalPath(checkpoint.parent_path(), process)
                         : JournalPath(checkpoint.parent_path().parent_path(), process);
}

namespace {

// The checkpoint's bytes: header then payload.
std::vector<std::uint8_t> Encode(const Checkpoint& c) {
  core::StateWriter p;
  p.Tag("SCEN", "");
  p.PutString(c.scenario_text);
  p.PutVector(c.local);
  p.Tag("FSWI", "");
  p.Put<std::uint64_t>(c.fsw_images.size());
  for (const auto& img : c.fsw_images) p.PutVector(img);
  p.Tag("STAT", "");
  p.PutVector(c.state);
  CheckpointHeader h = c.header;
  h.payload_bytes = p.size();
  h.payload_crc = Crc(p.bytes());
  auto out = EncodeHeader(h);
  out.insert(out.end(), p.bytes().begin(), p.bytes().end());
  return out;
}

fs::path TempOf(const fs::path& path) {
  return path.parent_path() / ("." + path.filename().string() + ".tmp");
}

// Writes `bytes` to the temporary file of `path`; its descriptor (to sync) or an error.
core::Result<int> WriteTemp(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  const fs::path tmp = TempOf(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return core::Error{fmt::format("{}: cannot create: {}", tmp.string(), std::strerror(errno))};
  auto s = WriteAll(fd, bytes.data(), bytes.size(), tmp);
  if (!s.ok()) {
    ::close(fd);
    std::error_code ec;
    fs::remove(tmp, ec);
    return s.error();
  }
  return fd;
}

// Syncs and closes the temporary file of `path`, renames it into place, syncs the directory.
core::Status Publish(const fs::path& path, int fd) {
  const fs::path tmp = TempOf(path);
  core::Status s;
  if (::fsync(fd) != 0)
    s = core::Error{fmt::format("{}: cannot sync: {}", tmp.string(), std::strerror(errno))};
  ::close(fd);
  std::error_code ec;
  if (s.ok()) {
    fs::rename(tmp, path, ec);
    if (ec) s = core::Error{fmt::format("{}: cannot rename into place: {}", path.string(), ec.message())};
  }
  if (!s.ok()) {
    fs::remove(tmp, ec);
    return s;
  }
  return SyncDirectory(path.parent_path());
}

}  // namespace

struct CheckpointWriter::Sync {
  std::thread thread;
  core::Status status;
};

CheckpointWriter::CheckpointWriter(fs::path dir, Journal journal, std::string process)
    : dir_(std::move(dir)), journal_(std::move(journal)), process_(std::move(process)) {}

CheckpointWriter::~CheckpointWriter() {
  (void)Wait();
}

core::Status CheckpointWriter::Wait() {
  if (!pending_) return {};
  pending_->thread.join();
  core::Status s = pending_->status;
  pending_.reset();
  return s;
}

core::Status CheckpointWriter::Write(std::vector<std::uint8_t> chunk, Checkpoint& c) {
  if (auto s = Wait(); !s.ok()) return s;
  c.header.journal_bytes = journal_.bytes() + kChunkHeaderBytes + chunk.size();
  const fs::path path = CheckpointPath(dir_, c.header.time, process_);
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec) return core::Error{fmt::format("{}: cannot create: {}", path.parent_path().string(), ec.message())};
  pending_ = std::make_unique<Sync>();
  Sync* p = pending_.get();
  p->thread = std::thread(
      [this, p, path, bytes = Encode(c), chunk = std::move(chunk), want = c.header.journal_bytes] {
        auto len = journal_.Append(chunk);
        if (!len.ok()) {
          p->status = len.error();
          return;
        }
        FAST_CHECK(*len == want, "the journal grew by another length than its chunk");
        auto fd = WriteTemp(path, bytes);
        p->status = fd.ok() ? Publish(path, *fd) : core::Status(fd.error());
      });
  return {};
}

core::Status CheckpointWriter::Finish() {
  return Wait();
}

core::Result<Checkpoint> ReadCheckpoint(const fs::path& path) {
  auto bytes = Slurp(path);
  if (!bytes.ok()) return bytes.error();
  const auto& b = *bytes;
  const std::string who = fmt::format("checkpoint {}", path.string());
  if (b.size() < 8 || std::memcmp(b.data(), kCheckpointMagic, 8) != 0)
    return core::Error{fmt::format("{}: not a FAST checkpoint (no FASTCKPT magic)", who)};
  if (b.size() < kCheckpointHeaderBytes)
    return core::Error{
        fmt::format("{}: truncated: {} bytes, a header alone is {}", who, b.size(), kCheckpointHeaderBytes)};
  core::StateReader r(std::span<const std::uint8_t>(b.data(), kCheckpointHeaderBytes));
  char magic[8];
  r.GetBytes(magic, 8);
  Checkpoint c;
  c.file = path;
  CheckpointHeader& h = c.header;
  r.Get(h.version);
  r.Get(h.byte_order);
  const auto header_bytes = r.Get<std::uint32_t>();
  if (h.version != kCheckpointVersion)
    return core::Error{fmt::format("{}: format version {}, this build reads version {}", who, h.version,
                                   kCheckpointVersion)};
  if (h.byte_order != kByteOrderMark)
    return core::Error{fmt::format("{}: written on a machine of the other byte order", who)};
  std::uint32_t crc = 0;
  std::memcpy(&crc, b.data() + kCheckpointHeaderBytes - 4, 4);
  if (header_bytes != kCheckpointHeaderBytes || crc != Crc({b.data(), kCheckpointHeaderBytes - 4}))
    return core::Error{fmt::format("{}: corrupt header (CRC mismatch)", who)};
  r.GetBytes(h.scenario_hash.data(), 32);
  char id[65] = {};
  r.GetBytes(id, 64);
  h.build_id = id;
  r.Get(h.time.ns);
  r.Get(h.journal_bytes);
  r.Get(h.payload_bytes);
  r.Get(h.payload_crc);
  if (b.size() - kCheckpointHeaderBytes < h.payload_bytes)
    return core::Error{fmt::format("{}: truncated: {} bytes of a {}-byte payload", who,
                                   b.size() - kCheckpointHeaderBytes, h.payload_bytes)};
  if (b.size() - kCheckpointHeaderBytes > h.payload_bytes)
    return core::Error{fmt::format("{}: {} bytes after the payload", who,
                                   b.size() - kCheckpointHeaderBytes - h.payload_bytes)};
  const std::span<const std::uint8_t> payload(b.data() + kCheckpointHeaderBytes, h.payload_bytes);
  if (Crc(payload) != h.payload_crc)
    return core::Error{fmt::format("{}: corrupt payload (CRC mismatch)", who)};
  if (h.build_id != BuildId())
    return core::Error{fmt::format("{}: written by another build of FAST (build id {}, this one is {})", who,
                                   h.build_id, BuildId())};
  core::StateReader p(payload);
  p.Expect("SCEN", "");
  c.scenario_text = p.GetString();
  p.GetVector(c.local);
  p.Expect("FSWI", "");
  const auto n = p.Get<std::uint64_t>();
  if (p.ok() && n > p.remaining()) p.Fail(fmt::format("{} flight-software images", n));
  for (std::uint64_t i = 0; i < n && p.ok(); ++i) {
    c.fsw_images.emplace_back();
    p.GetVector(c.fsw_images.back());
  }
  p.Expect("STAT", "");
  p.GetVector(c.state);
  if (!p.ok()) return core::Error{fmt::format("{}: malformed payload: {}", who, p.error())};
  return c;
}

core::Result<Journal> Journal::Open(const fs::path& path, std::uint64_t keep) {
  Journal j;
  j.path_ = path;
  j.fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (j.fd_ < 0) return core::Error{fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))};
  if (::ftruncate(j.fd_, static_cast<off_t>(keep)) != 0 ||
      ::lseek(j.fd_, static_cast<off_t>(keep), SEEK_SET) < 0)
    return core::Error{
        fmt::format("{}: cannot cut to {} bytes: {}", path.string(), keep, std::strerror(errno))};
  j.bytes_ = keep;
  return j;
}

Journal::Journal(Journal&& o) noexcept : fd_(o.fd_), bytes_(o.bytes_), path_(std::move(o.path_)) {
  o.fd_ = -1;
}

Journal& Journal::operator=(Journal&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    bytes_ = o.bytes_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}

Journal::~Journal() {
  if (fd_ >= 0) ::close(fd_);
}

core::Result<std::uint64_t> Journal::Append(const std::vector<std::uint8_t>& chunk) {
  std::uint8_t head[kChunkHeaderBytes];
  const std::uint32_t crc = Crc(chunk);
  const std::uint64_t n = chunk.size();
  std::memcpy(head, &kChunkMagic, 4);
  std::memcpy(head + 4, &crc, 4);
  std::memcpy(head + 8, &n, 8);
  auto s = WriteAll(fd_, head, sizeof head, path_);
  if (s.ok()) s = WriteAll(fd_, chunk.data(), chunk.size(), path_);
  if (s.ok() && ::fdatasync(fd_) != 0)
    s = core::Error{fmt::format("{}: cannot sync: {}", path_.string(), std::strerror(errno))};
  if (!s.ok()) {
    // Leave the file as the last checkpoint knows it.
    if (::ftruncate(fd_, static_cast<off_t>(bytes_)) == 0)
      (void)::lseek(fd_, static_cast<off_t>(bytes_), SEEK_SET);
    return s.error();
  }
  bytes_ += sizeof head + chunk.size();
  return bytes_;
}

core::Result<std::vector<std::vector<std::uint8_t>>> ReadJournal(const fs::path& path, std::uint64_t bytes) {
  std::vector<std::vector<std::uint8_t>> chunks;
  if (bytes == 0) return chunks;
  auto b = Slurp(path);
  if (!b.ok()) return core::Error{fmt::format("the checkpoint's journal: {}", b.error().message)};
  if (b->size() < bytes)
    return core::Error{fmt::format("journal {}: {} bytes, the checkpoint continues {} bytes of it",
                                   path.string(), b->size(), bytes)};
  std::uint64_t at = 0;
  while (at < bytes) {
    if (bytes - at < kChunkHeaderBytes)
      return core::Error{fmt::format("journal {}: a chunk header cut at byte {}", path.string(), at)};
    std::uint32_t magic = 0, crc = 0;
    std::uint64_t n = 0;
    std::memcpy(&magic, b->data() + at, 4);
    std::memcpy(&crc, b->data() + at + 4, 4);
    std::memcpy(&n, b->data() + at + 8, 8);
    if (magic != kChunkMagic)
      return core::Error{fmt::format("journal {}: no chunk at byte {}", path.string(), at)};
    if (n > bytes - at - kChunkHeaderBytes)
      return core::Error{
          fmt::format("journal {}: the chunk at byte {} runs past byte {}", path.string(), at, bytes)};
    const std::span<const std::uint8_t> c(b->data() + at + kChunkHeaderBytes, n);
    if (Crc(c) != crc)
      return core::Error{
          fmt::format("journal {}: corrupt chunk at byte {} (CRC mismatch)", path.string(), at)};
    chunks.emplace_back(c.begin(), c.end());
    at += kChunkHeaderBytes + n;
  }
  return chunks;
}

}  // namespace fast::run
