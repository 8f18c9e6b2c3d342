// Reflective memory between the simulator's side (ReflectiveMemory) and the flight software's
// (the C HAL, fsw/hal), over interfaces/test_rig.yaml and its generated header.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <chrono>
#include <cstring>
#include <thread>

#include "fast/rmem/interface_file.h"
#include "fast/rmem/memory.h"
#include "fsw_hal.h"
#include "test_rig_rmem.h"

namespace fast::rmem {
namespace {

const Layout& Rig() {
  static const Layout l = [] {
    auto r = LoadInterface(FAST_SOURCE_DIR "/interfaces/test_rig.yaml");
    FAST_CHECK(r.ok(), "test_rig.yaml must load");
    return std::move(r).value();
  }();
  return l;
}

std::string Name(const char* what) {
  return fmt::format("/fast.rmemtest{}.{}.rmem", getpid(), what);
}

std::unique_ptr<ReflectiveMemory> MakeBlock(const std::string& name, const Layout& l = Rig()) {
  shm_unlink(name.c_str());
  std::string report;
  auto m = ReflectiveMemory::Create(l, name, &report);
  EXPECT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(report, "");
  return std::move(*m);
}

std::string HalOpen(const std::string& name, std::uint64_t hash = TEST_RIG_RMEM_LAYOUT_HASH,
                    std::uint32_t size = TEST_RIG_RMEM_SIZE, fsw_hal* out = nullptr) {
  fsw_hal h;
  char err[512];
  if (fsw_open(&h, name.c_str(), hash, size, err, sizeof err) != FSW_OK) return err;
  if (out != nullptr) {
    *out = h;
  } else {
    fsw_close(&h);
  }
  return "ok";
}

std::string SimOpen(const std::string& name, const Layout& l = Rig()) {
  auto m = ReflectiveMemory::Open(l, name);
  return m.ok() ? "ok" : m.error().message;
}

// ---- interface files and the generated header

TEST(Interface, GeneratedHeaderAndSimulatorShareTheLayoutHash) {
  EXPECT_EQ(Rig().Hash(), TEST_RIG_RMEM_LAYOUT_HASH);
  EXPECT_EQ(Rig().size, TEST_RIG_RMEM_SIZE);
  const Block* gyro = Rig().Find("gyro");
  ASSERT_NE(gyro, nullptr);
  EXPECT_EQ(gyro->offset, TEST_RIG_GYRO_OFFSET);
  EXPECT_EQ(gyro->Find("rate_z")->offset, TEST_RIG_GYRO_RATE_Z_OFFSET);
  for (const char* f : {"fct_robot", "tpf", "test_rig"}) {
    auto l = LoadInterface(fmt::format("{}/interfaces/{}.yaml", FAST_SOURCE_DIR, f));
    EXPECT_TRUE(l.ok()) << l.error().message;
  }
}

TEST(Interface, RefusalsNameTheFileLineAndKey) {
  const std::string head =
      "interface: x\nversion: 1\nbyte_order: big\nsize: 0x400\nblocks:\n  - name: a\n    kind: sensor\n"
      "    device: d\n    offset: 0x100\n    size: 32\n    fields:\n";
  auto bad_type = ParseInterface(head + "      - {name: f, offset: 8, type: float, map: m}\n", "x.yaml");
  ASSERT_FALSE(bad_type.ok());
  EXPECT_EQ(bad_type.error().message,
            "x.yaml:12:36: key 'blocks[0].fields[0].type': unknown type 'float' (expected u32, i32, u64, "
            "i64, f32 or "
            "f64)");
  auto overlap = ParseInterface(head +
                                    "      - {name: f, offset: 8, type: u64, map: m}\n"
                                    "      - {name: g, offset: 12, type: u32, map: m}\n",
                                "x.yaml");
  ASSERT_FALSE(overlap.ok());
  EXPECT_EQ(overlap.error().message, "x.yaml: interface 'x': block 'a' field 'g': overlaps field 'f'");
  auto seq = ParseInterface(head + "      - {name: f, offset: 0, type: u32, map: m}\n", "x.yaml");
  ASSERT_FALSE(seq.ok());
  EXPECT_EQ(
      seq.error().message,
      "x.yaml: interface 'x': block 'a' field 'f': offset 0 overlaps the sequence word (fields start at 8)");
  auto align = ParseInterface(head + "      - {name: f, offset: 12, type: f64, map: m}\n", "x.yaml");
  ASSERT_FALSE(align.ok());
  EXPECT_EQ(align.error().message,
            "x.yaml: interface 'x': block 'a' field 'f': offset 12 is not a multiple of its width 8");
  auto little =
      ParseInterface("interface: x\nversion: 1\nbyte_order: little\nsize: 0x400\nblocks: []\n", "x.yaml");
  ASSERT_FALSE(little.ok());
  EXPECT_EQ(little.error().message,
            "x.yaml:3:13: key 'byte_order': 'little': version 1 registers are big-endian (big)");
  auto key = ParseInterface(head + "      - {name: f, offset: 8, type: u32, map: m, width: 4}\n", "x.yaml");
  ASSERT_FALSE(key.ok());
  EXPECT_EQ(
      key.error().message,
      "x.yaml:12:49: key 'blocks[0].fields[0].width': unknown key (expected one of name, offset, type, lsb, "
      "device, map)");
}

// ---- (d) refusals, mode, stale blocks

TEST(Memory, BlockIsOwnerOnly) {
  const std::string name = Name("mode");
  auto m = MakeBlock(name);
  struct stat st {};
  ASSERT_EQ(stat(("/dev/shm" + name).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(st.st_size, TEST_RIG_RMEM_SIZE);
  EXPECT_EQ(HalOpen(name), "ok");
  EXPECT_EQ(SimOpen(name), "ok");
  ASSERT_EQ(chmod(("/dev/shm" + name).c_str(), 0644), 0);
  const std::string want = fmt::format("reflective memory '{}': mode 0644 (expected 0600)", name);
  EXPECT_EQ(HalOpen(name), want);
  EXPECT_EQ(SimOpen(name), want);
}

TEST(Memory, WrongMagicVersionSizeAndLayoutHashAreEachRefusedWithTheirMessage) {
  const std::string name = Name("refuse");
  auto m = MakeBlock(name);
  const std::string who = fmt::format("reflective memory '{}'", name);

  m->WriteU32(off::kMagic, 0x12345678);
  EXPECT_EQ(HalOpen(name), who + ": bad magic 0x12345678 (expected 0x524d454d)");
  EXPECT_EQ(SimOpen(name), who + ": bad magic 0x12345678 (expected 0x524d454d)");
  m->WriteU32(off::kMagic, kMagic);

  m->WriteU32(off::kVersion, 2);
  EXPECT_EQ(HalOpen(name), who + ": version 2 (expected 1)");
  EXPECT_EQ(SimOpen(name), who + ": version 2 (expected 1)");
  m->WriteU32(off::kVersion, kVersion);

  // The object's real size against what the flight software was built for ...
  EXPECT_EQ(HalOpen(name, TEST_RIG_RMEM_LAYOUT_HASH, 8192), who + ": size 4096 bytes (expected 8192)");
  Layout bigger = Rig();
  bigger.size = 8192;
  EXPECT_EQ(SimOpen(name, bigger), who + ": size 4096 bytes (expected 8192)");
  // ... and the size the header claims.
  m->WriteU32(off::kSize, 8192);
  EXPECT_EQ(HalOpen(name), who + ": header size 8192 bytes (expected 4096)");
  EXPECT_EQ(SimOpen(name), who + ": header size 8192 bytes (expected 4096)");
  m->WriteU32(off::kSize, Rig().size);

  Layout other = Rig();
  other.blocks[0].fields[3].name = "omega_x";  // any change to the file changes the hash
  const std::string hash_msg =
      fmt::format("{}: layout hash {:#018x} (expected {:#018x}): built from another interface file", who,
                  Rig().Hash(), other.Hash());
  EXPECT_EQ(SimOpen(name, other), hash_msg);
  EXPECT_EQ(HalOpen(name, other.Hash()), hash_msg);
  EXPECT_EQ(HalOpen(name), "ok");
}

TEST(Memory, LiveBlockIsRefusedAndAStaleOneCleanedUp) {
  const std::string name = Name("stale");
  auto live = MakeBlock(name);
  auto again = ReflectiveMemory::Create(Rig(), name);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().message,
            fmt::format("reflective memory '{}': in use by live process {}", name, getpid()));
  live.reset();

  // A run that died without cleaning up: a child creates the block and vanishes.
  const pid_t child = fork();
  if (child == 0) {
    auto m = ReflectiveMemory::Create(Rig(), name);
    if (m.ok()) {
      (void)m->release();  // leaked on purpose: the block outlives its owner
    }
    _exit(m.ok() ? 0 : 1);
  }
  int st = 0;
  ASSERT_EQ(waitpid(child, &st, 0), child);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  struct stat sb {};
  ASSERT_EQ(stat(("/dev/shm" + name).c_str(), &sb), 0) << "the dead run's block is there";
  std::string report;
  auto fresh = ReflectiveMemory::Create(Rig(), name, &report);
  ASSERT_TRUE(fresh.ok()) << fresh.error().message;
  EXPECT_EQ(report,
            fmt::format("reflective memory '{}': removed a stale block of dead process {}", name, child));
  EXPECT_EQ((*fresh)->ReadU32(off::kOwnerPid), static_cast<std::uint32_t>(getpid()));
  EXPECT_EQ(HalOpen(name), "ok");
}

TEST(Memory, NamesComeFromRunAndSpacecraft) {
  EXPECT_EQ(BlockName("r42", "robot1").value(), "/fast.r42.robot1.rmem");
  EXPECT_FALSE(BlockName("r/42", "robot1").ok());
  EXPECT_EQ(BlockName("", "robot1").error().message,
            "reflective memory: run id '' must be 1 to 64 characters of [A-Za-z0-9_-]");
}

// ---- (e) byte order

TEST(Memory, RegistersAreBigEndianFromEitherSide) {
  const std::string name = Name("endian");
  auto m = MakeBlock(name);
  fsw_hal h;
  ASSERT_EQ(HalOpen(name, TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, &h), "ok");
  const std::uint8_t want[4] = {0x01, 0x02, 0x03, 0x04};

  // Raw registers.
  const std::uint32_t sim_reg = TEST_RIG_REGS_OFFSET + TEST_RIG_REGS_WORD_OFFSET;
  const std::uint32_t fsw_reg = TEST_RIG_REGS_FSW_OFFSET + TEST_RIG_REGS_FSW_WORD_OFFSET;
  m->WriteU32(sim_reg, 0x01020304);
  EXPECT_EQ(std::memcmp(m->base() + sim_reg, want, 4), 0);
  EXPECT_EQ(fsw_read_u32(&h, sim_reg), 0x01020304u);
  fsw_write_u32(&h, fsw_reg, 0x01020304);
  EXPECT_EQ(std::memcmp(m->base() + fsw_reg, want, 4), 0);
  EXPECT_EQ(m->ReadU32(fsw_reg), 0x01020304u);

  // Through the register blocks: the simulator's field codec and the generated accessors.
  std::memset(m->base() + sim_reg, 0, 4);
  std::memset(m->base() + fsw_reg, 0, 4);
  const Block& regs = *Rig().Find("regs");
  std::vector<std::uint8_t> img(regs.size, 0);
  EncodeFieldInt(img.data(), *regs.Find("word"), 0x01020304);
  m->Write(regs, img.data());
  EXPECT_EQ(std::memcmp(m->base() + sim_reg, want, 4), 0);
  std::uint8_t fimg[TEST_RIG_REGS_FSW_SIZE] = {};
  fsw_read_block(&h, TEST_RIG_REGS_OFFSET, TEST_RIG_REGS_SIZE, fimg);
  EXPECT_EQ(test_rig_regs_word(fimg), 0x01020304u);
  std::memset(fimg, 0, sizeof fimg);
  test_rig_regs_fsw_set_word(fimg, 0x01020304);
  fsw_write_block(&h, TEST_RIG_REGS_FSW_OFFSET, TEST_RIG_REGS_FSW_SIZE, fimg);
  EXPECT_EQ(std::memcmp(m->base() + fsw_reg, want, 4), 0);

  // A double as the big-endian IEEE 754 bytes (1.0 = 3f f0 00 ...), and the header's magic "RMEM".
  const Block& gyro = *Rig().Find("gyro");
  img.assign(gyro.size, 0);
  EncodeField(img.data(), *gyro.Find("rate_x"), 1.0);
  m->Write(gyro, img.data());
  const std::uint8_t one[8] = {0x3f, 0xf0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(std::memcmp(m->base() + TEST_RIG_GYRO_OFFSET + TEST_RIG_GYRO_RATE_X_OFFSET, one, 8), 0);
  EXPECT_EQ(std::memcmp(m->base(), "RMEM", 4), 0);
  fsw_close(&h);
}

// ---- interrupts, SCLK, mailboxes

TEST(Memory, InterruptAcknowledgeAndStop) {
  const std::string name = Name("irq");
  auto m = MakeBlock(name);
  m->SetRunState(RunState::kRunning);
  EXPECT_FALSE(m->WaitAck(1, 2'000'000, WaitMode::kBlocking)) << "nobody acknowledges";
  std::atomic<int> handled{0};
  std::atomic<int> result{-99};
  std::thread fsw([&] {
    fsw_hal h;
    if (HalOpen(name, TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, &h) != "ok") return;
    for (;;) {
      std::uint32_t irq = 0;
      const int s = fsw_wait_interrupt(&h, 5'000'000'000, &irq);
      if (s != FSW_OK) {
        result = s;
        break;
      }
      if (fsw_sclk_ns(&h) != 1'000'000 * static_cast<std::int64_t>(irq)) break;
      ++handled;
      fsw_ack(&h);
    }
    fsw_close(&h);
  });
  for (std::uint32_t i = 1; i <= 200; ++i) {
    m->SetSclk(1'000'000 * static_cast<std::int64_t>(i), i);
    ASSERT_EQ(m->RaiseInterrupt(), i);
    ASSERT_TRUE(m->WaitAck(i, 5'000'000'000, i % 2 ? WaitMode::kBlocking : WaitMode::kSpin)) << i;
  }
  m->Stop();
  fsw.join();
  EXPECT_EQ(handled, 200);
  EXPECT_EQ(result, FSW_STOP);
  EXPECT_EQ(m->acknowledged(), 200u);
  EXPECT_EQ(m->fsw_pid(), static_cast<std::uint32_t>(getpid()));
}

TEST(Memory, MailboxesCarryMessagesBothWays) {
  const std::string name = Name("mbox");
  auto m = MakeBlock(name);
  fsw_hal h;
  ASSERT_EQ(HalOpen(name, TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, &h), "ok");
  m->SetSclk(777, 1);
  const char hello[] = "hello, flight software";
  for (std::uint32_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(m->PushToFsw({.from = 3,
                              .to = 0,
                              .sclk_ns = 1000 + i,
                              .size = sizeof hello,
                              .data = reinterpret_cast<const std::uint8_t*>(hello)}));
  }
  EXPECT_FALSE(m->PushToFsw({.from = 3, .size = 1, .data = reinterpret_cast<const std::uint8_t*>(hello)}))
      << "4 slots";
  std::uint8_t big[65] = {};
  EXPECT_FALSE(m->PushToFsw({.from = 3, .size = 65, .data = big}));
  for (std::uint32_t i = 0; i < 4; ++i) {
    std::uint32_t from = 0, size = 0;
    std::int64_t tag = 0;
    char buf[64];
    ASSERT_EQ(fsw_isc_receive(&h, &from, &tag, buf, sizeof buf, &size), FSW_OK);
    EXPECT_EQ(from, 3u);
    EXPECT_EQ(tag, 1000 + i);
    EXPECT_EQ(size, sizeof hello);
    EXPECT_STREQ(buf, hello);
  }
  char buf[64];
  EXPECT_EQ(fsw_isc_receive(&h, nullptr, nullptr, buf, sizeof buf, nullptr), FSW_EMPTY);

  EXPECT_EQ(fsw_isc_send(&h, 5, "ping", 4), FSW_OK);
  EXPECT_EQ(fsw_isc_send(&h, 5, big, 65), FSW_TOO_BIG);
  MailboxMessage got;
  std::uint8_t rx[64];
  ASSERT_TRUE(m->PopFromFsw(&got, rx));
  EXPECT_EQ(got.to, 5u);
  EXPECT_EQ(got.sclk_ns, 777) << "time-tagged with the SCLK register";
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(got.data), got.size), "ping");
  EXPECT_FALSE(m->PopFromFsw(&got, rx));
  fsw_close(&h);
}

// ---- (b) never torn across processes

// Every field of the stress block derived from one counter c.
void FillStress(const Block& b, std::uint8_t* img, std::uint64_t c) {
  for (std::size_t i = 0; i < b.fields.size(); ++i) {
    const Field& f = b.fields[i];
    switch (f.type) {
      case FieldType::kU64:
        StoreBe64(img + f.offset, c * 0x9E3779B97F4A7C15ull + i);
        break;
      case FieldType::kI64:
        StoreBe64(img + f.offset,
                  static_cast<std::uint64_t>(-static_cast<std::int64_t>(c) - static_cast<std::int64_t>(i)));
        break;
      default:
        StoreBe64(img + f.offset,
                  std::bit_cast<std::uint64_t>(static_cast<double>(c) * 0.5 + static_cast<double>(i)));
        break;
    }
  }
}

TEST(Memory, AReaderNeverSeesATornBlockWhileAnotherProcessWritesAtFullSpeed) {
  constexpr std::uint64_t kUpdates = 1'000'000;
  const std::string name = Name("torn");
  auto m = MakeBlock(name);
  const Block& b = *Rig().Find("stress");
  const std::uint32_t go = TEST_RIG_REGS_OFFSET + TEST_RIG_REGS_WORD_OFFSET;
  const pid_t writer = fork();
  if (writer == 0) {
    auto w = ReflectiveMemory::Open(Rig(), name);
    if (!w.ok()) _exit(1);
    while ((*w)->ReadU32(go) == 0) {
    }
    std::vector<std::uint8_t> img(b.size, 0);
    // At least kUpdates updates, then on until the reader has seen them race (it says when).
    for (std::uint64_t c = 1; c <= kUpdates || (*w)->ReadU32(go) != 2; ++c) {
      FillStress(b, img.data(), c);
      (*w)->Write(b, img.data());
    }
    _exit(0);
  }
  fsw_hal h;
  ASSERT_EQ(HalOpen(name, TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, &h), "ok");
  m->WriteU32(go, 1);
  std::uint8_t img[TEST_RIG_STRESS_SIZE];
  std::vector<std::uint8_t> expect(b.size, 0);
  long reads = 0, torn = 0, retries = 0, distinct = 0;
  std::uint64_t last = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (last < kUpdates || retries == 0) {
    retries += fsw_read_block(&h, TEST_RIG_STRESS_OFFSET, TEST_RIG_STRESS_SIZE, img);
    ++reads;
    if (LoadBe32(img) == 0) continue;  // not written yet
    // The counter from the first field's f64 (c * 0.5 + 2 for field 2) decides the expected image.
    const double f2 = std::bit_cast<double>(LoadBe64(img + b.fields[2].offset));
    const auto c = static_cast<std::uint64_t>((f2 - 2.0) * 2.0);
    FillStress(b, expect.data(), c);
    if (std::memcmp(img + kBlockHeaderBytes, expect.data() + kBlockHeaderBytes, b.size - kBlockHeaderBytes) !=
        0)
      ++torn;
    if (c != last) ++distinct;
    last = c;
    if ((reads & 0xfff) == 0 && std::chrono::steady_clock::now() > deadline) break;
  }
  m->WriteU32(go, 2);
  int st = 0;
  ASSERT_EQ(waitpid(writer, &st, 0), writer);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  EXPECT_GE(last, kUpdates);
  EXPECT_EQ(torn, 0);
  EXPECT_GT(retries, 0) << "the reader raced the writer";
  EXPECT_EQ(LoadBe32(img), 2 * last) << "sequence word: two steps per update";
  RecordProperty("reads", std::to_string(reads));
  RecordProperty("retries", std::to_string(retries));
  std::printf("torn-read test: %ld reads, %ld distinct samples, %ld retries, %ld torn\n", reads, distinct,
              retries, torn);
  fsw_close(&h);
}

}  // namespace
}  // namespace fast::rmem
