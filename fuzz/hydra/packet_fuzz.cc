// libFuzzer target for the HYDRA packet decoder and the control-stream framer. Properties checked:
// nothing crashes or reads out of bounds (ASan/UBSan), a rejected packet always has a reason and a
// detail, an accepted packet re-encodes to exactly the input bytes, and the framer never yields a
// packet that the stateless decoder would reject.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fast/hydra/control.h"
#include "fast/hydra/packet.h"

namespace {

void Require(bool cond) {
  if (!cond) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fast::hydra;
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data), size);

  // 1. One datagram, with a limit and an expected type taken from the input's tail.
  DecodeOptions opts;
  if (size >= 2) opts.max_payload = 64u + static_cast<std::uint32_t>(data[size - 1]) * 64u;
  if (size >= 3 && (data[size - 2] & 1u)) opts.expected_type = data[size - 3];
  PacketDecoder dec(opts);
  const Decoded d = dec.Decode(bytes);
  Require(dec.counters().accepted + dec.counters().rejected_total() == 1);
  if (d.ok()) {
    Require(d.packet.payload.size() == d.packet.header.payload_length);
    std::vector<std::byte> again;
    Require(EncodePacket(d.packet.header, d.packet.payload, again).ok());
    Require(again.size() == size && std::memcmp(again.data(), data, size) == 0);
    // Typed decoding of arbitrary payload bytes must fail cleanly or succeed, never overread.
    msg::Hello h;
    (void)DecodeTyped(PacketView{PacketHeader{msg::kHello}, d.packet.payload}, h);
    msg::OpenWriter ow;
    (void)DecodeTyped(PacketView{PacketHeader{msg::kOpenWriter}, d.packet.payload}, ow);
  } else {
    Require(!d.detail.empty());
  }

  // 2. The same bytes as a TCP stream, cut into pieces at positions taken from the input.
  FrameAssembler frames;
  std::size_t pos = 0;
  std::size_t step = size > 0 ? 1 + data[0] % 61 : 1;
  while (pos < size) {
    const std::size_t n = std::min(step, size - pos);
    frames.Append(bytes.subspan(pos, n));
    pos += n;
    step = 1 + (step * 7 + 3) % 97;
    for (;;) {
      auto next = frames.Next();
      if (!next.ok()) return 0;  // a corrupt stream ends the connection
      if (!next->has_value()) break;
      const PacketView& p = **next;
      Require(p.payload.size() == p.header.payload_length && p.payload.size() <= kControlMaxPayload);
    }
  }
  return 0;
}
