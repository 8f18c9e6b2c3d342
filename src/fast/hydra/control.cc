#include "fast/hydra/control.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace fast::hydra {

std::string_view ToString(RunState s) {
  switch (s) {
    case RunState::kStopped:
      return "stopped";
    case RunState::kRunning:
      return "running";
    case RunState::kPaused:
      return "paused";
  }
  return "unknown";
}

core::Result<RunState> ParseRunCommand(std::string_view s) {
  if (s == "start") {
    return RunState::kRunning;
  }
  if (s == "pause") {
    return RunState::kPaused;
  }
  if (s == "stop") {
    return RunState::kStopped;
  }
  return core::Error{fmt::format("unknown run command '{}' (start, pause or stop)", s)};
}

core::Result<std::optional<PacketView>> FrameAssembler::Next() {
  // Packets are parsed at an offset; the consumed front is dropped only once it is at least half of
  // the buffer, so a burst of n packets costs O(n) and not O(n^2) moves.
  if (consumed_ > 0 && (consumed_ == buf_.size() || consumed_ >= buf_.size() / 2)) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<long>(consumed_));
    consumed_ = 0;
  }
  const std::span<const std::byte> rest = std::span<const std::byte>(buf_).subspan(consumed_);
  if (rest.size() < kPacketOverhead) {
    return std::optional<PacketView>{};
  }
  auto le = [&](std::size_t at, int n) {
    std::uint32_t v = 0;
    for (int i = 0; i < n; ++i) {
      v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(rest[at + i])) << (8 * i);
    }
    return v;
  };
  const std::uint32_t length = le(12, 4);
  if (le(0, 4) != kPacketMagic || le(4, 2) != kPacketVersion || length > kControlMaxPayload) {
    // Garbage or a lying length: let the decoder name the fault instead of waiting for bytes.
    Decoded d = decoder_.Decode(rest.first(kPacketOverhead));
    return core::Error{fmt::format("corrupt control stream: {}: {}", ToString(*d.reason), d.detail)};
  }
  const std::size_t want = kPacketOverhead + length;
  if (rest.size() < want) {
    return std::optional<PacketView>{};
  }
  current_.assign(rest.begin(), rest.begin() + static_cast<long>(want));
  consumed_ += want;
  Decoded d = decoder_.Decode(current_);
  if (!d.ok()) {
    return core::Error{fmt::format("corrupt control stream: {}: {}", ToString(*d.reason), d.detail)};
  }
  return std::optional<PacketView>{d.packet};
}

core::Result<std::string> NewToken() {
  unsigned char raw[kTokenChars / 2];
  std::size_t got = 0;
  while (got < sizeof raw) {
    const ssize_t n = getrandom(raw + got, sizeof raw - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got < sizeof raw) {
    std::ifstream f("/dev/urandom", std::ios::binary);
    f.read(reinterpret_cast<char*>(raw), sizeof raw);
    if (!f) return core::Error{"no random bytes for the run token (getrandom and /dev/urandom failed)"};
  }
  std::string out;
  for (unsigned char b : raw) out += fmt::format("{:02x}", b);
  return out;
}

core::Status WriteTokenFile(const std::string& path, const std::string& token) {
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) return core::Error{fmt::format("token file {}: {}", path, std::strerror(errno)), "", path};
  struct stat st {};
  std::string why;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_uid != geteuid()) {
    why = "not a regular file of this user";
  } else if (fchmod(fd, 0600) != 0) {
    why = std::strerror(errno);
  } else {
    const std::string line = token + "\n";
    if (write(fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) why = std::strerror(errno);
  }
  close(fd);
  if (!why.empty()) return core::Error{fmt::format("token file {}: {}", path, why), "", path};
  return {};
}

core::Result<std::string> ReadTokenFile(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return core::Error{fmt::format("token file {}: {}", path, std::strerror(errno)), "", path};
  struct stat st {};
  std::string why;
  char buf[258];
  ssize_t n = 0;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    why = "not a regular file";
  } else if (st.st_uid != geteuid()) {
    why = "owned by another user";
  } else if ((st.st_mode & 077) != 0) {
    why = fmt::format("mode {:04o}: others may read or write it (chmod 600)", st.st_mode & 07777);
  } else {
    n = read(fd, buf, sizeof buf);
  }
  close(fd);
  if (why.empty()) {
    std::string_view v(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
    v = v.substr(0, v.find('\n'));
    bool printable = !v.empty() && v.size() <= 256;
    for (char c : v) printable = printable && c > ' ' && c < 127;
    if (printable) return std::string(v);
    why = "its first line is not a token of 1 to 256 printable characters";
  }
  return core::Error{fmt::format("token file {}: {}", path, why), "", path};
}

std::string RuntimeTokenPath(const std::string& host, std::uint16_t port, bool create_dir) {
  std::string dir;
  if (const char* x = std::getenv("XDG_RUNTIME_DIR"); x != nullptr && *x == '/') {
    dir = std::string(x) + "/fast-hydra";
  } else {
    dir = fmt::format("/tmp/fast-hydra-{}", geteuid());
  }
  if (create_dir) (void)mkdir(dir.c_str(), 0700);
  struct stat st {};
  if (lstat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode) || st.st_uid != geteuid() ||
      (st.st_mode & 077) != 0) {
    return "";
  }
  return fmt::format("{}/{}-{}.token", dir, host, port);
}

std::string HostIdentity() {
  std::string boot;
  std::ifstream f("/proc/sys/kernel/random/boot_id");
  std::getline(f, boot);
  struct stat st {};
  const auto netns = stat("/proc/self/ns/net", &st) == 0 ? static_cast<unsigned long long>(st.st_ino) : 0ull;
  return fmt::format("{}/net:{}", boot, netns);
}

}  // namespace fast::hydra
