#include "fast/hydra/packet.h"

#include <fmt/format.h>

#include "fast/hydra/crc32c.h"

namespace fast::hydra {
namespace {

void StoreLe(std::byte* p, std::uint64_t v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    p[i] = static_cast<std::byte>((v >> (8 * i)) & 0xFFu);
  }
}

std::uint64_t LoadLe(const std::byte* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(p[i])) << (8 * i);
  }
  return v;
}

Decoded Reject(RejectReason r, std::string detail) {
  Decoded d;
  d.reason = r;
  d.detail = std::move(detail);
  return d;
}

}  // namespace

std::string_view ToString(RejectReason r) {
  switch (r) {
    case RejectReason::kTruncated:
      return "truncated";
    case RejectReason::kBadMagic:
      return "bad-magic";
    case RejectReason::kWrongVersion:
      return "wrong-version";
    case RejectReason::kOversized:
      return "oversized";
    case RejectReason::kLengthMismatch:
      return "length-mismatch";
    case RejectReason::kBadCrc:
      return "bad-crc";
    case RejectReason::kWrongType:
      return "wrong-type";
  }
  return "unknown";
}

core::Result<std::size_t> EncodePacketInto(const PacketHeader& header, std::span<const std::byte> payload,
                                           std::span<std::byte> out) {
  if (payload.size() > kHardMaxPayload) {
    return core::Error{
        fmt::format("payload of {} bytes exceeds the {} byte limit", payload.size(), kHardMaxPayload)};
  }
  const std::size_t total = kPacketOverhead + payload.size();
  if (out.size() < total) {
    return core::Error{fmt::format("buffer of {} bytes cannot hold a {} byte packet", out.size(), total)};
  }
  std::byte* p = out.data();
  StoreLe(p + 0, kPacketMagic, 4);
  StoreLe(p + 4, header.version, 2);
  StoreLe(p + 6, header.flags, 2);
  StoreLe(p + 8, header.type_id, 4);
  StoreLe(p + 12, payload.size(), 4);
  StoreLe(p + 16, header.sequence, 8);
  StoreLe(p + 24, static_cast<std::uint64_t>(header.sclk_ns), 8);
  StoreLe(p + 32, static_cast<std::uint64_t>(header.true_time_ns), 8);
  if (!payload.empty()) {
    std::memcpy(p + kHeaderBytes, payload.data(), payload.size());
  }
  const std::uint32_t crc = Crc32c(std::span<const std::byte>(p, kHeaderBytes + payload.size()));
  StoreLe(p + kHeaderBytes + payload.size(), crc, 4);
  return total;
}

core::Status EncodePacket(const PacketHeader& header, std::span<const std::byte> payload,
                          std::vector<std::byte>& out) {
  if (payload.size() > kHardMaxPayload) {
    return core::Error{
        fmt::format("payload of {} bytes exceeds the {} byte limit", payload.size(), kHardMaxPayload)};
  }
  out.resize(kPacketOverhead + payload.size());
  auto n = EncodePacketInto(header, payload, out);
  if (!n.ok()) {
    return n.error();
  }
  return {};
}

Decoded DecodePacket(std::span<const std::byte> bytes, const DecodeOptions& options) {
  const std::size_t n = bytes.size();
  if (n < kPacketOverhead) {
    return Reject(RejectReason::kTruncated,
                  fmt::format("{} bytes, shorter than the {} byte header and CRC", n, kPacketOverhead));
  }
  const std::byte* p = bytes.data();
  const auto magic = static_cast<std::uint32_t>(LoadLe(p, 4));
  if (magic != kPacketMagic) {
    return Reject(RejectReason::kBadMagic,
                  fmt::format("magic 0x{:08x}, expected 0x{:08x}", magic, kPacketMagic));
  }
  const auto version = static_cast<std::uint16_t>(LoadLe(p + 4, 2));
  if (version != kPacketVersion) {
    return Reject(RejectReason::kWrongVersion,
                  fmt::format("version {}, expected {}", version, kPacketVersion));
  }
  const auto length = static_cast<std::uint32_t>(LoadLe(p + 12, 4));
  const std::uint32_t limit = std::min(options.max_payload, kHardMaxPayload);
  if (length > limit) {
    return Reject(RejectReason::kOversized,
                  fmt::format("payload length {} above the limit {}", length, limit));
  }
  const std::size_t want = kPacketOverhead + static_cast<std::size_t>(length);
  if (n < want) {
    return Reject(RejectReason::kTruncated, fmt::format("{} bytes, the length field says {}", n, want));
  }
  if (n > want) {
    return Reject(RejectReason::kLengthMismatch, fmt::format("{} bytes, the length field says {}", n, want));
  }
  const std::uint32_t stored = static_cast<std::uint32_t>(LoadLe(p + kHeaderBytes + length, 4));
  const std::uint32_t computed = Crc32c(bytes.first(kHeaderBytes + length));
  if (stored != computed) {
    return Reject(RejectReason::kBadCrc, fmt::format("CRC 0x{:08x}, computed 0x{:08x}", stored, computed));
  }
  Decoded d;
  PacketHeader& h = d.packet.header;
  h.version = version;
  h.flags = static_cast<std::uint16_t>(LoadLe(p + 6, 2));
  h.type_id = static_cast<std::uint32_t>(LoadLe(p + 8, 4));
  h.payload_length = length;
  h.sequence = LoadLe(p + 16, 8);
  h.sclk_ns = static_cast<std::int64_t>(LoadLe(p + 24, 8));
  h.true_time_ns = static_cast<std::int64_t>(LoadLe(p + 32, 8));
  if (options.expected_type && h.type_id != *options.expected_type) {
    return Reject(RejectReason::kWrongType,
                  fmt::format("type {}, expected {}", h.type_id, *options.expected_type));
  }
  d.packet.payload = bytes.subspan(kHeaderBytes, length);
  return d;
}

std::uint64_t PacketCounters::rejected_total() const {
  std::uint64_t s = 0;
  for (auto c : rejected) {
    s += c;
  }
  return s;
}

Decoded PacketDecoder::Decode(std::span<const std::byte> bytes) {
  Decoded d = DecodePacket(bytes, options_);
  if (d.ok()) {
    ++counters_.accepted;
  } else {
    ++counters_.rejected[static_cast<std::size_t>(*d.reason)];
  }
  return d;
}

}  // namespace fast::hydra
