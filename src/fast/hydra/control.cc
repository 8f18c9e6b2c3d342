#include "fast/hydra/control.h"

#include <fmt/format.h>
#include <sys/stat.h>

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
  // Compact what earlier calls consumed.
  if (consumed_ > 0) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<long>(consumed_));
    consumed_ = 0;
  }
  if (buf_.size() < kPacketOverhead) {
    return std::optional<PacketView>{};
  }
  auto le = [&](std::size_t at, int n) {
    std::uint32_t v = 0;
    for (int i = 0; i < n; ++i) {
      v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(buf_[at + i])) << (8 * i);
    }
    return v;
  };
  const std::uint32_t length = le(12, 4);
  if (le(0, 4) != kPacketMagic || le(4, 2) != kPacketVersion || length > kControlMaxPayload) {
    // Garbage or a lying length: let the decoder name the fault instead of waiting for bytes.
    Decoded d = decoder_.Decode(std::span(buf_).first(kPacketOverhead));
    return core::Error{fmt::format("corrupt control stream: {}: {}", ToString(*d.reason), d.detail)};
  }
  const std::size_t want = kPacketOverhead + length;
  if (buf_.size() < want) {
    return std::optional<PacketView>{};
  }
  current_.assign(buf_.begin(), buf_.begin() + static_cast<long>(want));
  consumed_ = want;
  Decoded d = decoder_.Decode(current_);
  if (!d.ok()) {
    return core::Error{fmt::format("corrupt control stream: {}: {}", ToString(*d.reason), d.detail)};
  }
  return std::optional<PacketView>{d.packet};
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
