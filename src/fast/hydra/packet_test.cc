#include "fast/hydra/packet.h"

#include <gtest/gtest.h>

#include <random>

#include "fast/hydra/crc32c.h"

namespace fast::hydra {
namespace {

std::vector<std::byte> Bytes(std::initializer_list<int> v) {
  std::vector<std::byte> out;
  for (int b : v) {
    out.push_back(static_cast<std::byte>(b));
  }
  return out;
}

std::span<const std::byte> AsBytes(std::string_view s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

// Independently computed (bitwise CRC-32C in Python) golden packet.
const std::vector<std::byte> kGolden =
    Bytes({0x46, 0x48, 0x59, 0x44, 0x01, 0x00, 0x00, 0x00, 0x07, 0x00, 0x00, 0x00, 0x03, 0x00, 0x00, 0x00,
           0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, 0xfe, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
           0xe8, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xaa, 0xbb, 0xcc, 0x92, 0x85, 0xbc, 0x6f});

PacketHeader GoldenHeader() {
  PacketHeader h;
  h.type_id = 7;
  h.sequence = 0x0102030405060708ull;
  h.sclk_ns = -2;
  h.true_time_ns = 1000;
  return h;
}

TEST(Crc32c, MatchesTheCheckValueAndThePortableTable) {
  EXPECT_EQ(Crc32c(AsBytes("123456789")), 0xE3069283u);
  EXPECT_EQ(Crc32cPortable(AsBytes("123456789")), 0xE3069283u);
  EXPECT_EQ(Crc32c({}), 0u);
  std::mt19937 rng(5);
  for (std::size_t n = 0; n < 300; ++n) {
    std::vector<std::byte> d(n);
    for (auto& b : d) {
      b = static_cast<std::byte>(rng() & 0xFF);
    }
    ASSERT_EQ(Crc32c(d), Crc32cPortable(d)) << n;
    // Continuation equals the one-shot CRC.
    const std::size_t cut = n / 3;
    ASSERT_EQ(Crc32c(std::span(d).subspan(cut), Crc32c(std::span(d).first(cut))), Crc32c(d)) << n;
  }
}

TEST(Packet, EncodesTheGoldenBytes) {
  std::vector<std::byte> out;
  ASSERT_TRUE(EncodePacket(GoldenHeader(), Bytes({0xaa, 0xbb, 0xcc}), out).ok());
  EXPECT_EQ(out, kGolden);
  std::array<std::byte, 46> small{};
  auto r = EncodePacketInto(GoldenHeader(), Bytes({0xaa, 0xbb, 0xcc}), small);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "buffer of 46 bytes cannot hold a 47 byte packet");
}

TEST(Packet, DecodesTheGoldenBytes) {
  Decoded d = DecodePacket(kGolden);
  ASSERT_TRUE(d.ok()) << d.detail;
  PacketHeader want = GoldenHeader();
  want.payload_length = 3;
  EXPECT_EQ(d.packet.header, want);
  EXPECT_EQ(std::vector<std::byte>(d.packet.payload.begin(), d.packet.payload.end()),
            Bytes({0xaa, 0xbb, 0xcc}));
}

TEST(Packet, EveryTruncationIsRejectedAsTruncated) {
  PacketDecoder dec;
  for (std::size_t n = 0; n < kGolden.size(); ++n) {
    Decoded d = dec.Decode(std::span(kGolden).first(n));
    ASSERT_FALSE(d.ok()) << n;
    EXPECT_EQ(*d.reason, RejectReason::kTruncated) << n << ": " << d.detail;
  }
  EXPECT_EQ(dec.counters().count(RejectReason::kTruncated), kGolden.size());
  EXPECT_EQ(dec.counters().rejected_total(), kGolden.size());
  EXPECT_EQ(dec.counters().accepted, 0u);
  EXPECT_EQ(DecodePacket(std::span(kGolden).first(43)).detail,
            "43 bytes, shorter than the 44 byte header and CRC");
  EXPECT_EQ(DecodePacket(std::span(kGolden).first(46)).detail, "46 bytes, the length field says 47");
}

// The reason a single bit flip must produce, by the documented check order.
RejectReason ExpectedForFlip(std::size_t byte, std::uint32_t new_length, std::uint32_t length) {
  if (byte < 4) {
    return RejectReason::kBadMagic;
  }
  if (byte < 6) {
    return RejectReason::kWrongVersion;
  }
  if (byte >= 12 && byte < 16) {
    if (new_length > kDefaultMaxPayload) {
      return RejectReason::kOversized;
    }
    return new_length > length ? RejectReason::kTruncated : RejectReason::kLengthMismatch;
  }
  return RejectReason::kBadCrc;
}

TEST(Packet, EveryBitFlipInHeaderPayloadAndCrcIsRejectedWithTheRightReason) {
  // A longer payload so flips land in every region.
  std::vector<std::byte> payload(100);
  for (std::size_t i = 0; i < payload.size(); ++i) {
    payload[i] = static_cast<std::byte>(i * 7 + 3);
  }
  std::vector<std::byte> good;
  ASSERT_TRUE(EncodePacket(GoldenHeader(), payload, good).ok());
  PacketDecoder dec;
  std::array<std::uint64_t, kRejectReasonCount> expected_counts{};
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<std::byte> bad = good;
      bad[i] ^= static_cast<std::byte>(1 << bit);
      std::uint32_t new_length = 100;
      if (i >= 12 && i < 16) {
        new_length ^= 1u << (8 * (i - 12) + bit);
      }
      const RejectReason want = ExpectedForFlip(i, new_length, 100);
      Decoded d = dec.Decode(bad);
      ASSERT_FALSE(d.ok()) << "byte " << i << " bit " << bit;
      ASSERT_EQ(*d.reason, want) << "byte " << i << " bit " << bit << ": " << d.detail;
      ++expected_counts[static_cast<std::size_t>(want)];
    }
  }
  EXPECT_EQ(dec.counters().rejected, expected_counts);
  EXPECT_EQ(dec.counters().rejected_total(), good.size() * 8);
  // 4 magic bytes, 2 version bytes; the other 32 header+payload+CRC bytes outside length are CRC failures.
  EXPECT_EQ(dec.counters().count(RejectReason::kBadMagic), 32u);
  EXPECT_EQ(dec.counters().count(RejectReason::kWrongVersion), 16u);
  EXPECT_EQ(dec.counters().count(RejectReason::kBadCrc), (good.size() - 10) * 8);
}

TEST(Packet, EveryFalseLengthIsRejected) {
  for (std::uint32_t len = 0; len <= 200; ++len) {
    std::vector<std::byte> bad = kGolden;
    for (int i = 0; i < 4; ++i) {
      bad[12 + i] = static_cast<std::byte>((len >> (8 * i)) & 0xFF);
    }
    Decoded d = DecodePacket(bad);
    if (len == 3) {
      ASSERT_TRUE(d.ok());
      continue;
    }
    ASSERT_FALSE(d.ok()) << len;
    EXPECT_EQ(*d.reason, len > 3 ? RejectReason::kTruncated : RejectReason::kLengthMismatch) << len;
  }
  std::vector<std::byte> huge = kGolden;
  huge[15] = std::byte{0xff};
  Decoded d = DecodePacket(huge);
  EXPECT_EQ(*d.reason, RejectReason::kOversized);
  EXPECT_EQ(d.detail, "payload length 4278190083 above the limit 65536");
  // Extra bytes after a valid packet are a length mismatch, not silently ignored.
  std::vector<std::byte> longer = kGolden;
  longer.push_back(std::byte{0});
  EXPECT_EQ(*DecodePacket(longer).reason, RejectReason::kLengthMismatch);
}

TEST(Packet, LimitsVersionAndTypeAreEnforced) {
  std::vector<std::byte> big;
  ASSERT_TRUE(EncodePacket(GoldenHeader(), std::vector<std::byte>(300), big).ok());
  DecodeOptions opts;
  opts.max_payload = 299;
  EXPECT_EQ(*DecodePacket(big, opts).reason, RejectReason::kOversized);
  opts.max_payload = 300;
  EXPECT_TRUE(DecodePacket(big, opts).ok());

  PacketHeader v2 = GoldenHeader();
  v2.version = 2;
  std::vector<std::byte> other;
  ASSERT_TRUE(EncodePacket(v2, {}, other).ok());
  Decoded d = DecodePacket(other);
  EXPECT_EQ(*d.reason, RejectReason::kWrongVersion);
  EXPECT_EQ(d.detail, "version 2, expected 1");

  PacketDecoder typed(DecodeOptions{kDefaultMaxPayload, 8});
  d = typed.Decode(kGolden);
  EXPECT_EQ(*d.reason, RejectReason::kWrongType);
  EXPECT_EQ(d.detail, "type 7, expected 8");
  EXPECT_EQ(typed.counters().count(RejectReason::kWrongType), 1u);
  EXPECT_EQ(ToString(RejectReason::kWrongType), "wrong-type");
  EXPECT_EQ(ToString(RejectReason::kBadCrc), "bad-crc");
}

struct Sample {
  static constexpr std::uint32_t kTypeId = 42;
  std::uint16_t a = 0;
  std::int32_t b = 0;
  double c = 0;
  std::array<float, 2> d{};
  bool e = false;
  std::string name;
  std::vector<std::int16_t> list;
  template <typename V>
  void Fields(V& v) {
    v(a, b, c, d, e, name, list);
  }
  friend bool operator==(const Sample&, const Sample&) = default;
};

TEST(Marshal, WritesFieldsLittleEndianWithoutPadding) {
  Sample s{0x1234, -2, 1.0, {1.0f, -2.0f}, true, "ab", {-1, 2}};
  std::vector<std::byte> out;
  Encoder enc(out);
  enc.Put(s);
  EXPECT_EQ(out, Bytes({0x34, 0x12,                                         // a
                        0xfe, 0xff, 0xff, 0xff,                             // b
                        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f,     // c = 1.0
                        0x00, 0x00, 0x80, 0x3f, 0x00, 0x00, 0x00, 0xc0,     // d
                        0x01,                                               // e
                        0x02, 0x00, 0x00, 0x00, 0x61, 0x62,                 // name
                        0x02, 0x00, 0x00, 0x00, 0xff, 0xff, 0x02, 0x00}));  // list
}

TEST(Marshal, TypedRoundTripAndRejectsShortOrLongPayloads) {
  Sample s{7, 123456, -3.25, {0.5f, 8.0f}, true, "imu", {1, 2, 3}};
  std::vector<std::byte> pkt;
  ASSERT_TRUE(EncodeTyped(s, GoldenHeader(), pkt).ok());
  Decoded d = DecodePacket(pkt);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.packet.header.type_id, 42u);
  Sample back;
  ASSERT_TRUE(DecodeTyped(d.packet, back).ok());
  EXPECT_EQ(back, s);

  // A payload one byte short and one byte long.
  PacketView shorter = d.packet;
  shorter.payload = d.packet.payload.first(d.packet.payload.size() - 1);
  auto st = DecodeTyped(shorter, back);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "payload of type 42 ends early (39 bytes)");
  std::vector<std::byte> longer(d.packet.payload.begin(), d.packet.payload.end());
  longer.push_back(std::byte{9});
  PacketView lv = d.packet;
  lv.payload = longer;
  st = DecodeTyped(lv, back);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "payload of type 42 has 1 trailing bytes");
}

TEST(Marshal, LyingCountsNeverAllocateOrOverread) {
  // A string/vector count of 2^32-1 with 3 bytes behind it.
  auto in = Bytes({0xff, 0xff, 0xff, 0xff, 1, 2, 3});
  Decoder dec(in);
  std::vector<std::uint64_t> v;
  dec.Get(v);
  EXPECT_FALSE(dec.ok());
  EXPECT_TRUE(v.empty());
  Decoder dec2(in);
  std::string s;
  dec2.Get(s);
  EXPECT_FALSE(dec2.ok());
  // A bool that is neither 0 nor 1 is malformed.
  auto b = Bytes({2});
  Decoder dec3(b);
  bool flag = false;
  dec3.Get(flag);
  EXPECT_FALSE(dec3.ok());
}

}  // namespace
}  // namespace fast::hydra
