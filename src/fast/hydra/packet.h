// Packets: a fixed little-endian header, a payload of marshaled plain data and a CRC-32C trailer.
//
// Wire layout (all little-endian, 44 bytes + payload):
//   0  u32 magic 0x44594846 ("FHYD")   4 u16 version (1)   6 u16 flags (reserved, 0)
//   8  u32 type id                     12 u32 payload length
//   16 u64 sequence number             24 i64 SCLK time tag [ns]   32 i64 true time tag [ns]
//   40 payload bytes                   40+n u32 CRC-32C of bytes [0, 40+n)
//
// Decoding never trusts the length field. Checks run in this order and the first failure is the
// reason: kTruncated (fewer bytes than a header + CRC), kBadMagic, kWrongVersion, kOversized (length
// above the decoder's limit), kTruncated (fewer bytes than the length says), kLengthMismatch (more
// bytes than the length says), kBadCrc, kWrongType (a valid packet of another type than expected).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/error.h"
#include "fast/hydra/marshal.h"

namespace fast::hydra {

inline constexpr std::uint32_t kPacketMagic = 0x44594846u;  // bytes 'F' 'H' 'Y' 'D'
inline constexpr std::uint16_t kPacketVersion = 1;
inline constexpr std::size_t kHeaderBytes = 40;
inline constexpr std::size_t kCrcBytes = 4;
inline constexpr std::size_t kPacketOverhead = kHeaderBytes + kCrcBytes;
inline constexpr std::uint32_t kDefaultMaxPayload = 64 * 1024;
inline constexpr std::uint32_t kHardMaxPayload = 16 * 1024 * 1024;

struct PacketHeader {
  std::uint32_t type_id = 0;
  std::uint64_t sequence = 0;
  std::int64_t sclk_ns = 0;
  std::int64_t true_time_ns = 0;
  std::uint32_t payload_length = 0;  // filled in by encoding
  std::uint16_t version = kPacketVersion;
  std::uint16_t flags = 0;

  friend bool operator==(const PacketHeader&, const PacketHeader&) = default;
};

enum class RejectReason : std::uint8_t {
  kTruncated = 0,
  kBadMagic,
  kWrongVersion,
  kOversized,
  kLengthMismatch,
  kBadCrc,
  kWrongType,
};
inline constexpr std::size_t kRejectReasonCount = 7;

// Stable lower-case name of a reason ("truncated", "bad-magic", ...).
std::string_view ToString(RejectReason r);

// A decoded packet; `payload` points into the buffer that was decoded.
struct PacketView {
  PacketHeader header;
  std::span<const std::byte> payload;
};

// Either a packet or the reason (and a one-line detail) it was rejected.
struct Decoded {
  std::optional<RejectReason> reason;
  std::string detail;  // empty when accepted
  PacketView packet;
  bool ok() const { return !reason.has_value(); }
};

struct DecodeOptions {
  std::uint32_t max_payload = kDefaultMaxPayload;
  std::optional<std::uint32_t> expected_type;
};

// Stateless decode of exactly one packet occupying all of `bytes`.
Decoded DecodePacket(std::span<const std::byte> bytes, const DecodeOptions& options = {});

// Writes header + payload + CRC into `out` (resized). Fails if the payload exceeds kHardMaxPayload.
core::Status EncodePacket(const PacketHeader& header, std::span<const std::byte> payload,
                          std::vector<std::byte>& out);
// Same into a caller buffer; returns the packet size, or an error if `out` is too small.
core::Result<std::size_t> EncodePacketInto(const PacketHeader& header, std::span<const std::byte> payload,
                                           std::span<std::byte> out);

struct PacketCounters {
  std::uint64_t accepted = 0;
  std::array<std::uint64_t, kRejectReasonCount> rejected{};
  std::uint64_t rejected_total() const;
  std::uint64_t count(RejectReason r) const { return rejected[static_cast<std::size_t>(r)]; }
};

// A decoder that counts what it accepts and rejects (one per receiving endpoint; not thread-safe).
class PacketDecoder {
 public:
  explicit PacketDecoder(DecodeOptions options = {}) : options_(options) {}
  Decoded Decode(std::span<const std::byte> bytes);
  const PacketCounters& counters() const { return counters_; }
  const DecodeOptions& options() const { return options_; }

 private:
  DecodeOptions options_;
  PacketCounters counters_;
};

// Typed payloads: T has static members kTypeId (u32) and Fields() (see marshal.h).
template <typename T>
core::Status EncodeTyped(const T& value, PacketHeader header, std::vector<std::byte>& out) {
  std::vector<std::byte> payload;
  Encoder enc(payload);
  enc.Put(value);
  header.type_id = T::kTypeId;
  return EncodePacket(header, payload, out);
}

template <typename T>
core::Status DecodeTyped(const PacketView& packet, T& out) {
  if (packet.header.type_id != T::kTypeId) {
    return core::Error{"packet type " + std::to_string(packet.header.type_id) + " is not the expected " +
                       std::to_string(T::kTypeId)};
  }
  Decoder dec(packet.payload);
  dec.Get(out);
  if (!dec.ok()) {
    return core::Error{"payload of type " + std::to_string(T::kTypeId) + " ends early (" +
                       std::to_string(packet.payload.size()) + " bytes)"};
  }
  if (!dec.Done()) {
    return core::Error{"payload of type " + std::to_string(T::kTypeId) + " has " +
                       std::to_string(dec.remaining()) + " trailing bytes"};
  }
  return {};
}

}  // namespace fast::hydra
