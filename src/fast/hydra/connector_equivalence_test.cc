// The same packet stream gives the same received bytes and order through inproc, shm and dds.
#include <gtest/gtest.h>
#include <unistd.h>

#include "fast/hydra/connector.h"
#include "fast/hydra/packet.h"
#include "network_namespace.h"

namespace fast::hydra {
namespace {

std::vector<std::vector<std::byte>> Stream() {
  std::vector<std::vector<std::byte>> out;
  for (std::uint32_t i = 0; i < 400; ++i) {
    std::vector<std::byte> payload((i * 37) % 1000 + (i % 5 == 0 ? 0 : 1));
    for (std::size_t k = 0; k < payload.size(); ++k) {
      payload[k] = static_cast<std::byte>((i + k * 13) & 0xFF);
    }
    PacketHeader h;
    h.type_id = 100 + i % 3;
    h.sequence = i;
    h.sclk_ns = static_cast<std::int64_t>(i) * 1'000'000 + 7;
    h.true_time_ns = static_cast<std::int64_t>(i) * 1'000'000;
    std::vector<std::byte> pkt;
    EXPECT_TRUE(EncodePacket(h, payload, pkt).ok());
    out.push_back(std::move(pkt));
  }
  return out;
}

std::vector<std::vector<std::byte>> RunThrough(Transport t,
                                               const std::vector<std::vector<std::byte>>& stream) {
  LinkSpec spec;
  spec.name = std::string("equiv-") + std::string(ToString(t)) + "-" + std::to_string(getpid());
  spec.max_message_bytes = 2048;
  spec.depth = 64;
  spec.send_timeout_ns = 5'000'000'000;
  auto c = GetConnector(t);
  EXPECT_TRUE(c.ok());
  auto w = c.value()->OpenWriter(spec);
  EXPECT_TRUE(w.ok()) << w.error().message;
  auto r = c.value()->OpenReader(spec, WaitMode::kBlocking);
  EXPECT_TRUE(r.ok()) << r.error().message;
  std::vector<std::vector<std::byte>> got;
  if (!w.ok() || !r.ok()) {
    return got;
  }
  EXPECT_TRUE(w.value()->WaitForReader(10'000'000'000).ok());
  std::vector<std::byte> buf(2048);
  PacketDecoder dec;
  // Interleave sending and receiving so the 64-deep rings never block the single thread.
  std::size_t sent = 0;
  while (got.size() < stream.size()) {
    while (sent < stream.size() && sent < got.size() + 32) {
      EXPECT_TRUE(w.value()->Send(stream[sent]).ok());
      ++sent;
    }
    auto n = r.value()->Receive(buf, 5'000'000'000);
    EXPECT_TRUE(n.ok());
    if (!n.ok() || *n == 0) {
      break;  // a 5 s silence is a failure the comparison reports
    }
    got.emplace_back(buf.begin(), buf.begin() + static_cast<long>(*n));
    EXPECT_TRUE(dec.Decode(got.back()).ok());
  }
  EXPECT_EQ(dec.counters().accepted, stream.size());
  EXPECT_EQ(dec.counters().rejected_total(), 0u);
  return got;
}

TEST(ConnectorEquivalence, SameBytesAndOrderThroughInprocShmAndDds) {
  // DDS binds every address: keep it inside a network namespace of this test's own.
  const std::string why = testing::EnterPrivateNetworkNamespace();
  if (!why.empty()) {
    // CI runs as root and must run these; elsewhere, without the privilege, say why and skip.
    if (geteuid() == 0) FAIL() << why;
    GTEST_SKIP() << why;
  }
  const auto stream = Stream();
  const auto inproc = RunThrough(Transport::kInproc, stream);
  const auto shm = RunThrough(Transport::kShm, stream);
  ASSERT_EQ(inproc.size(), stream.size());
  EXPECT_EQ(inproc, stream);
  EXPECT_EQ(shm, stream);
  EXPECT_EQ(inproc, shm);
  // Under ThreadSanitizer the DDS part is left out, as in the tests below: Debian's libddsc is not
  // built with it and its atomics read as races. The dev and ASan stages run it.
#if !defined(__SANITIZE_THREAD__)
  const auto dds = RunThrough(Transport::kDds, stream);
  EXPECT_EQ(dds, stream);
  EXPECT_EQ(shm, dds);
#endif
}

// Latest-value delivery means the same on every connector: a reader that was away sees only the
// newest message, once.
TEST(ConnectorEquivalence, LatestValueGivesOnlyTheNewestMessageOnEveryConnector) {
  const std::string why = testing::EnterPrivateNetworkNamespace();
  if (!why.empty()) {
    // CI runs as root and must run these; elsewhere, without the privilege, say why and skip.
    if (geteuid() == 0) FAIL() << why;
    GTEST_SKIP() << why;
  }
  const auto stream = Stream();
  std::vector<Transport> transports = {Transport::kInproc, Transport::kShm};
#if !defined(__SANITIZE_THREAD__)
  transports.push_back(Transport::kDds);
#endif
  for (Transport t : transports) {
    LinkSpec spec;
    spec.name = std::string("latest-") + std::string(ToString(t)) + "-" + std::to_string(getpid());
    spec.delivery = Delivery::kLatestValue;
    spec.max_message_bytes = 2048;
    auto c = GetConnector(t);
    ASSERT_TRUE(c.ok());
    auto w = c.value()->OpenWriter(spec);
    ASSERT_TRUE(w.ok()) << w.error().message;
    auto r = c.value()->OpenReader(spec, WaitMode::kBlocking);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_TRUE(w.value()->WaitForReader(10'000'000'000).ok());
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(w.value()->Send(stream[static_cast<std::size_t>(i)]).ok());
    }
    std::vector<std::byte> buf(2048);
    auto n = r.value()->Receive(buf, 5'000'000'000);
    ASSERT_TRUE(n.ok());
    EXPECT_EQ(std::vector<std::byte>(buf.begin(), buf.begin() + static_cast<long>(*n)), stream[4])
        << ToString(t);
    auto again = r.value()->Receive(buf, 50'000'000);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(*again, 0u) << ToString(t);
  }
}

// Reliable back-pressure means the same on every connector: with `depth` messages unread the next
// send waits for the send timeout and fails; nothing is dropped, the reader then gets all in order.
TEST(ConnectorEquivalence, ReliableSendFailsAfterTheTimeoutWhenDepthMessagesAreUnread) {
  const std::string why = testing::EnterPrivateNetworkNamespace();
  if (!why.empty()) {
    // CI runs as root and must run these; elsewhere, without the privilege, say why and skip.
    if (geteuid() == 0) FAIL() << why;
    GTEST_SKIP() << why;
  }
  const auto stream = Stream();
  std::vector<std::pair<Transport, std::string>> cases = {
      {Transport::kInproc, "ring full for 50 ms: the reader is not draining"},
      {Transport::kShm, "ring full for 50 ms: the reader is not draining"}};
#if !defined(__SANITIZE_THREAD__)
  cases.emplace_back(Transport::kDds, "DDS link full for 50 ms: the reader is not draining");
#endif
  for (const auto& [t, message] : cases) {
    LinkSpec spec;
    spec.name = std::string("depth-") + std::string(ToString(t)) + "-" + std::to_string(getpid());
    spec.depth = 4;
    spec.max_message_bytes = 2048;
    spec.send_timeout_ns = 50'000'000;
    auto c = GetConnector(t);
    ASSERT_TRUE(c.ok());
    auto w = c.value()->OpenWriter(spec);
    ASSERT_TRUE(w.ok()) << w.error().message;
    auto r = c.value()->OpenReader(spec, WaitMode::kBlocking);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_TRUE(w.value()->WaitForReader(10'000'000'000).ok());
    for (std::size_t i = 0; i < 4; ++i) {
      ASSERT_TRUE(w.value()->Send(stream[i]).ok()) << ToString(t) << " " << i;
    }
    auto full = w.value()->Send(stream[4]);
    ASSERT_FALSE(full.ok()) << ToString(t);
    EXPECT_EQ(full.message(), message);
    std::vector<std::byte> buf(2048);
    for (std::size_t i = 0; i < 4; ++i) {
      auto n = r.value()->Receive(buf, 5'000'000'000);
      ASSERT_TRUE(n.ok() && *n > 0) << ToString(t) << " " << i;
      EXPECT_EQ(std::vector<std::byte>(buf.begin(), buf.begin() + static_cast<long>(*n)), stream[i])
          << ToString(t);
    }
    EXPECT_EQ(r.value()->Receive(buf, 20'000'000).value(), 0u) << ToString(t);
  }
}

}  // namespace
}  // namespace fast::hydra
