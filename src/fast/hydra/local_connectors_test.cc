#include "fast/hydra/local_connectors.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <thread>

#include "fast/hydra/ring.h"

namespace fast::hydra {
namespace {

std::string UniqueName(const char* tag) {
  return std::string(tag) + "-" + std::to_string(getpid());
}

std::vector<std::byte> Message(std::uint32_t i, std::size_t n) {
  std::vector<std::byte> m(n);
  for (std::size_t k = 0; k < n; ++k) {
    m[k] = static_cast<std::byte>((std::size_t{i} * 31 + k) & 0xFF);
  }
  return m;
}

LinkSpec Spec(const std::string& name, std::uint32_t depth = 8, std::uint32_t max_bytes = 256) {
  LinkSpec s;
  s.name = name;
  s.depth = depth;
  s.max_message_bytes = max_bytes;
  s.send_timeout_ns = 20'000'000;
  return s;
}

class Connectors : public ::testing::TestWithParam<Transport> {
 protected:
  Connector& connector() { return GetParam() == Transport::kShm ? ShmConnector() : InprocConnector(); }
};

TEST_P(Connectors, DeliversEveryMessageInOrderAcrossWraparound) {
  LinkSpec spec = Spec(UniqueName("wrap"), 4, 300);
  auto w = connector().OpenWriter(spec);
  ASSERT_TRUE(w.ok()) << w.error().message;
  auto r = connector().OpenReader(spec, WaitMode::kBlocking);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(w.value()->transport(), GetParam());
  std::vector<std::byte> buf(300);
  std::uint32_t next_read = 0;
  for (std::uint32_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(w.value()->Send(Message(i, 1 + i % 300)).ok());
    if (i % 3 == 2) {  // drain in bursts so the ring runs full and wraps
      for (;;) {
        auto n = r.value()->TryReceive(buf);
        ASSERT_TRUE(n.ok());
        if (*n == 0) {
          break;
        }
        ASSERT_EQ(std::vector<std::byte>(buf.begin(), buf.begin() + static_cast<long>(*n)),
                  Message(next_read, 1 + next_read % 300));
        ++next_read;
      }
    }
  }
  while (next_read < 1000) {
    auto n = r.value()->TryReceive(buf);
    ASSERT_TRUE(n.ok());
    ASSERT_GT(*n, 0u);
    ++next_read;
  }
  EXPECT_EQ(r.value()->TryReceive(buf).value(), 0u);
}

TEST_P(Connectors, ReliableSendTimesOutWhenTheReaderStalls) {
  LinkSpec spec = Spec(UniqueName("full"), 4, 64);
  auto w = connector().OpenWriter(spec);
  ASSERT_TRUE(w.ok());
  auto r = connector().OpenReader(spec, WaitMode::kBlocking);
  ASSERT_TRUE(r.ok());
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(w.value()->Send(Message(i, 10)).ok());
  }
  auto st = w.value()->Send(Message(4, 10));
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "ring full for 20 ms: the reader is not draining");
  auto big = w.value()->Send(Message(0, 65));
  EXPECT_EQ(big.message(), "message of 65 bytes does not fit a 64 byte slot");
  std::vector<std::byte> small(10);
  EXPECT_EQ(r.value()->TryReceive(small).error().message,
            "receive buffer of 10 bytes is smaller than the 64 byte slot");
}

TEST_P(Connectors, LatestValueKeepsOnlyTheNewest) {
  LinkSpec spec = Spec(UniqueName("latest"));
  spec.delivery = Delivery::kLatestValue;
  auto w = connector().OpenWriter(spec);
  ASSERT_TRUE(w.ok());
  auto r = connector().OpenReader(spec, WaitMode::kBusyPoll);
  ASSERT_TRUE(r.ok());
  std::vector<std::byte> buf(256);
  EXPECT_EQ(r.value()->TryReceive(buf).value(), 0u);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(w.value()->Send(Message(i, 20 + i)).ok());
  }
  auto n = r.value()->TryReceive(buf);
  ASSERT_EQ(*n, 24u);
  EXPECT_EQ(std::vector<std::byte>(buf.begin(), buf.begin() + 24), Message(4, 24));
  EXPECT_EQ(r.value()->TryReceive(buf).value(), 0u);  // already seen
}

TEST_P(Connectors, BlockingReceiveWakesOnDataAndSeesTheWriterClose) {
  LinkSpec spec = Spec(UniqueName("wake"));
  auto w = connector().OpenWriter(spec);
  ASSERT_TRUE(w.ok());
  auto r = connector().OpenReader(spec, WaitMode::kBlocking);
  ASSERT_TRUE(r.ok());
  std::vector<std::byte> buf(256);
  EXPECT_EQ(r.value()->Receive(buf, 1000000).value(), 0u);  // 1 ms timeout, nothing sent
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    (void)w.value()->Send(Message(9, 33));
  });
  auto n = r.value()->Receive(buf, 5'000'000'000);
  t.join();
  ASSERT_EQ(*n, 33u);
  EXPECT_EQ(std::vector<std::byte>(buf.begin(), buf.begin() + 33), Message(9, 33));
  EXPECT_TRUE(r.value()->WriterAlive());
  w.value().reset();
  EXPECT_FALSE(r.value()->WriterAlive());
}

INSTANTIATE_TEST_SUITE_P(Local, Connectors, ::testing::Values(Transport::kInproc, Transport::kShm),
                         [](const auto& p) { return std::string(ToString(p.param)); });

TEST(Inproc, OneWriterAndOneReaderPerLink) {
  LinkSpec spec = Spec(UniqueName("dup"));
  EXPECT_EQ(InprocConnector().OpenReader(spec, WaitMode::kBlocking).error().message,
            "inproc link '" + spec.name + "' has no writer");
  auto w = InprocConnector().OpenWriter(spec);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(InprocConnector().OpenWriter(spec).error().message,
            "inproc link '" + spec.name + "' already has a writer");
  auto r = InprocConnector().OpenReader(spec, WaitMode::kBlocking);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(InprocConnector().OpenReader(spec, WaitMode::kBlocking).error().message,
            "inproc link '" + spec.name + "' already has a reader");
}

TEST(Shm, BlockIsOwnerOnlyAndUnlinkedOnceMapped) {
  LinkSpec spec = Spec(UniqueName("mode"));
  auto w = ShmConnector().OpenWriter(spec);
  ASSERT_TRUE(w.ok());
  const std::string path = "/dev/shm" + ShmObjectName(spec.name);
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(static_cast<std::size_t>(st.st_size), RingBlockBytes(Delivery::kReliable, 8, 256));
  auto r = ShmConnector().OpenReader(spec, WaitMode::kBlocking);
  ASSERT_TRUE(r.ok());
  EXPECT_NE(stat(path.c_str(), &st), 0);  // no name left behind
}

// Creates a shm object by hand with the given header, size and mode.
void MakeObject(const std::string& link, const RingGeometry& g, std::size_t size, mode_t mode) {
  const std::string obj = ShmObjectName(link);
  shm_unlink(obj.c_str());
  int fd = shm_open(obj.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(fchmod(fd, mode), 0);
  ASSERT_EQ(ftruncate(fd, static_cast<off_t>(size)), 0);
  ASSERT_EQ(pwrite(fd, &g, sizeof g, 0), static_cast<ssize_t>(sizeof g));
  close(fd);
}

TEST(Shm, ReaderChecksModeSizeMagicVersionAndGeometryBeforeMapping) {
  const std::string link = UniqueName("bad");
  const std::string obj = ShmObjectName(link);
  LinkSpec spec = Spec(link, 8, 256);
  const std::size_t size = RingBlockBytes(Delivery::kReliable, 8, 256);
  RingGeometry good{kRingMagic, kRingVersion, 0, size, 8, 256, 1, 0};

  auto open_error = [&] { return ShmConnector().OpenReader(spec, WaitMode::kBlocking).error().message; };

  MakeObject(link, good, size, 0644);
  EXPECT_EQ(open_error(), obj + " has mode 0644, expected owner-only 0600");
  MakeObject(link, good, 100, 0600);
  EXPECT_EQ(open_error(), obj + " is 100 bytes, outside [256, 1073741824]");
  RingGeometry g = good;
  g.magic = 0x1234;
  MakeObject(link, g, size, 0600);
  EXPECT_EQ(open_error(), obj + ": bad magic 0x0000000000001234 (expected 0x474e495241594846)");
  g = good;
  g.version = 9;
  MakeObject(link, g, size, 0600);
  EXPECT_EQ(open_error(), obj + ": layout version 9 (expected 1)");
  g = good;
  g.total_bytes = size + 64;
  MakeObject(link, g, size, 0600);
  EXPECT_EQ(open_error(), obj + ": header says " + std::to_string(size + 64) + " bytes but the block has " +
                              std::to_string(size));
  g = good;
  g.slot_count = 16;  // claims more slots than the block holds
  MakeObject(link, g, size, 0600);
  EXPECT_EQ(open_error(), obj + ": geometry needs " +
                              std::to_string(RingBlockBytes(Delivery::kReliable, 16, 256)) +
                              " bytes but the block has " + std::to_string(size));
  g = good;
  g.slot_count = 6;
  MakeObject(link, g, size, 0600);
  EXPECT_EQ(open_error(), obj + ": inconsistent geometry: 6 slots of 256 bytes");
  shm_unlink(obj.c_str());
  EXPECT_EQ(open_error(), "shm_open " + obj + ": No such file or directory");
}

TEST(Shm, AnotherProcessReadsEveryMessageInOrderInBothWaitModes) {
  for (WaitMode mode : {WaitMode::kBlocking, WaitMode::kBusyPoll}) {
    LinkSpec spec = Spec(UniqueName(mode == WaitMode::kBlocking ? "xproc-b" : "xproc-p"), 16, 128);
    spec.send_timeout_ns = 5'000'000'000;
    auto w = ShmConnector().OpenWriter(spec);
    ASSERT_TRUE(w.ok());
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      auto r = ShmConnector().OpenReader(spec, mode);
      if (!r.ok()) {
        _exit(2);
      }
      std::vector<std::byte> buf(128);
      for (std::uint32_t i = 0; i < 20000; ++i) {
        auto n = r.value()->Receive(buf, 5'000'000'000);
        if (!n.ok() || *n != 1 + i % 128) {
          _exit(3);
        }
        // Compared in place: GCC 12 reports a copy of the prefix here under -Wfree-nonheap-object
        // where nothing is freed wrongly.
        const std::vector<std::byte> want = Message(i, 1 + i % 128);
        if (!std::equal(buf.begin(), buf.begin() + static_cast<long>(*n), want.begin(), want.end())) {
          _exit(4);
        }
      }
      _exit(0);
    }
    for (std::uint32_t i = 0; i < 20000; ++i) {
      ASSERT_TRUE(w.value()->Send(Message(i, 1 + i % 128)).ok()) << i;
    }
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
}

}  // namespace
}  // namespace fast::hydra
