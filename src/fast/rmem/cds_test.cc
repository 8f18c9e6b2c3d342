// The flight software's critical data store: the interface file's cds region, the HAL's
// fsw_cds_register / fsw_ack / fsw_cds_restore, and the simulator's SaveImage / LoadImage.
//   - the cds key read and checked (exact messages), in the layout hash and the generated header;
//   - the stored form is big-endian with a fixed layout, whatever the struct's;
//   - a program (fsw/tests/cds_probe.c, rate_damping, fct_formation, tpf_formation) stopped after
//     N cycles and resumed by a fresh instance on a fresh block loaded from the image gives, over
//     N + M cycles, the outputs of one uninterrupted run bit for bit, as a thread and as a process;
//   - a state of another description, of another size or taken mid-write is refused.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "cds_driver.h"
#include "fast/rmem/interface_file.h"
#include "fast/rmem/memory.h"
#include "fct_formation.h"
#include "fsw_app.h"
#include "fsw_hal.h"
#include "test_rig_rmem.h"
#include "tpf_formation.h"

extern "C" int cds_probe_main(int argc, char** argv);

namespace fast::rmem {
namespace {

using cds_driver::CycleOutput;
using cds_driver::Driver;
using cds_driver::Rig;

// ---- the interface file's cds key

constexpr const char* kHead = R"(interface: t
version: 1
byte_order: big
size: 0x1000
mailboxes: {to_fsw: 0x800, from_fsw: 0xA00, slots: 4, slot_bytes: 64}
)";
constexpr const char* kBlocks = R"(blocks:
  - name: gyro
    kind: sensor
    device: gyro
    offset: 0x100
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}
)";

std::string Parse(const std::string& cds_line) {
  auto r = ParseInterface(std::string(kHead) + cds_line + kBlocks, "t.yaml");
  return r.ok() ? "ok" : r.error().message;
}

TEST(CdsInterface, TheRegionIsReadIntoTheLayoutHashAndHeader) {
  auto r = ParseInterface(std::string(kHead) + "cds: {offset: 0xC00, size: 0x400}\n" + kBlocks, "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->cds.offset, 0xC00u);
  EXPECT_EQ(r->cds.size, 0x400u);
  EXPECT_EQ(r->cds.capacity(), 0x400u - 32u);
  EXPECT_NE(r->Canonical().find("cds offset 3072 size 1024 header 32\n"), std::string::npos);
  // The hash covers it; a layout without one keeps the hash it had before the key existed.
  auto none = ParseInterface(std::string(kHead) + kBlocks, "t.yaml");
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->cds.present());
  EXPECT_EQ(none->Canonical().find("cds"), std::string::npos);
  EXPECT_NE(none->Hash(), r->Hash());
  auto moved = ParseInterface(std::string(kHead) + "cds: {offset: 0xC00, size: 0x200}\n" + kBlocks, "t.yaml");
  ASSERT_TRUE(moved.ok());
  EXPECT_NE(moved->Hash(), r->Hash());
  // The generated header of the test rig.
  EXPECT_EQ(Rig().cds.offset, TEST_RIG_RMEM_CDS_OFFSET);
  EXPECT_EQ(Rig().cds.size, TEST_RIG_RMEM_CDS_SIZE);
  EXPECT_EQ(Rig().cds.capacity(), TEST_RIG_RMEM_CDS_CAPACITY);
}

TEST(CdsInterface, EveryVehicleInterfaceHasOne) {
  for (const char* name : {"fct_robot", "tpf", "test_rig"}) {
    auto l = LoadInterface(fmt::format("{}/interfaces/{}.yaml", FAST_SOURCE_DIR, name));
    ASSERT_TRUE(l.ok()) << l.error().message;
    EXPECT_TRUE(l->cds.present()) << name;
  }
}

TEST(CdsInterface, BadRegionsAreRefusedWithTheKey) {
  EXPECT_EQ(Parse("cds: {offset: 0xC10, size: 0x400}\n"),
            "t.yaml:6:15: key 'cds.offset': 0xc10 is not 64-byte aligned");
  EXPECT_EQ(Parse("cds: {offset: 0xC00, size: 100}\n"),
            "t.yaml:6:28: key 'cds.size': 100 must be a multiple of 64, at least 64");
  EXPECT_EQ(Parse("cds: {offset: 0xC00, size: 0}\n"),
            "t.yaml:6:28: key 'cds.size': 0 must be a multiple of 64, at least 64");
  EXPECT_EQ(Parse("cds: {offset: 0x40, size: 0x40}\n"),
            "t.yaml:6:15: key 'cds.offset': 0x40 is inside the system region [0, 0x100)");
  EXPECT_EQ(Parse("cds: {offset: 0xC00, size: 0x800}\n"),
            "t.yaml:6:6: key 'cds': [0xc00, 0x1400) runs past the block's 4096 bytes");
  EXPECT_EQ(Parse("cds: {offset: 0x100, size: 0x40}\n"),
            "t.yaml:6:6: key 'cds': [0x100, 0x140) overlaps block 'gyro' [0x100, 0x140)");
  EXPECT_EQ(Parse("cds: {offset: 0x900, size: 0x40}\n"),
            "t.yaml:6:6: key 'cds': [0x900, 0x940) overlaps mailbox to_fsw [0x800, 0xa00)");
  EXPECT_EQ(Parse("cds: {offset: 0xC00}\n"), "t.yaml:6:6: key 'cds.size': missing");
  EXPECT_EQ(Parse("cds: {offset: 0xC00, size: 64, name: x}\n"),
            "t.yaml:6:32: key 'cds.name': unknown key (expected one of offset, size)");
  EXPECT_EQ(Parse("cds: {offset: -1, size: 64}\n"),
            "t.yaml:6:15: key 'cds.offset': expected an unsigned integer (decimal or 0x hex), got '-1'");
}

TEST(CdsInterface, ValidateChecksTheRegionToo) {
  Layout l = Rig();
  l.cds = {0x140, 64};
  EXPECT_EQ(l.Validate().message(), "interface 'test_rig': cds overlaps block 'wheels'");
  l.cds = {0xC20, 64};
  EXPECT_EQ(l.Validate().message(), "interface 'test_rig': cds offset 0xc20 is not 64-byte aligned");
  l.cds = {0xC00, 32};
  EXPECT_EQ(l.Validate().message(),
            "interface 'test_rig': cds size 32 must be a multiple of 64, at least 64");
}

// ---- the HAL's side, driven from this process

std::string HalOpen(const std::string& name, fsw_hal* h, const Layout& l = Rig()) {
  char err[512];
  return fsw_open(h, name.c_str(), l.Hash(), l.size, err, sizeof err) == FSW_OK ? "ok" : err;
}

// A state whose stored form is known byte for byte.
struct Sample {
  double d;
  std::uint32_t u;
  std::uint8_t b[3];
  std::int16_t s;
  std::int64_t i;
  float f;
};
const fsw_cds_field kSample[] = {
    {"d", offsetof(Sample, d), FSW_CDS_F64, 1, nullptr, 0, 0},
    {"u", offsetof(Sample, u), FSW_CDS_U32, 1, nullptr, 0, 0},
    {"b", offsetof(Sample, b), FSW_CDS_U8, 3, nullptr, 0, 0},
    {"s", offsetof(Sample, s), FSW_CDS_I16, 1, nullptr, 0, 0},
    {"i", offsetof(Sample, i), FSW_CDS_I64, 1, nullptr, 0, 0},
    {"f", offsetof(Sample, f), FSW_CDS_F32, 1, nullptr, 0, 0},
};
constexpr std::uint32_t kSampleFields = sizeof kSample / sizeof kSample[0];

std::string Register(fsw_hal* h, void* state, std::uint32_t size, const fsw_cds_field* f, std::uint32_t n) {
  char err[512];
  return fsw_cds_register(h, state, size, f, n, err, sizeof err) == FSW_OK ? "ok" : err;
}

TEST(CdsHal, TheStoredFormIsBigEndianAndPacked) {
  Driver d("bytes");
  fsw_hal h;
  ASSERT_EQ(HalOpen(d.name(), &h), "ok");
  Sample s{1.0, 0x01020304u, {0xA1, 0xA2, 0xA3}, -2, 0x1112131415161718, 1.0f};
  ASSERT_EQ(Register(&h, &s, sizeof s, kSample, kSampleFields), "ok");
  // 8 + 4 + 3 + (pad 1) 2 + (pad 6) 8 + 4, whatever the compiler's struct (40 bytes here)
  EXPECT_EQ(fsw_cds_stored_bytes(kSample, kSampleFields), 36u);
  EXPECT_EQ(d.mem().cds().flags, 0u) << "registering leaves the region alone";
  d.mem().RaiseInterrupt();
  std::uint32_t irq = 0;
  ASSERT_EQ(fsw_wait_interrupt(&h, 1'000'000'000, &irq), FSW_OK);
  fsw_ack(&h);
  const CdsHeader c = d.mem().cds();
  EXPECT_EQ(c.seq, 2u);
  EXPECT_EQ(c.flags, cds::kValid);
  EXPECT_EQ(c.bytes, 36u);
  EXPECT_EQ(c.description_hash, fsw_cds_description_hash(kSample, kSampleFields));
  EXPECT_EQ(c.irq, 1u);
  const std::uint8_t want[36] = {0x3F, 0xF0, 0,    0,    0,    0,    0,    0,     // d = 1.0
                                 0x01, 0x02, 0x03, 0x04,                          // u
                                 0xA1, 0xA2, 0xA3, 0,    0xFF, 0xFE,              // b, pad, s = -2
                                 0,    0,    0,    0,    0,    0,                 // pad to 8
                                 0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, 0x18,  // i
                                 0x3F, 0x80, 0,    0};                            // f = 1.0
  const std::uint8_t* stored = d.mem().base() + TEST_RIG_RMEM_CDS_OFFSET + cds::kHeaderBytes;
  EXPECT_EQ(std::memcmp(stored, want, sizeof want), 0);
  EXPECT_EQ(d.mem().acknowledged(), 1u) << "saved, then acknowledged";
  fsw_close(&h);
}

TEST(CdsHal, RestoreIsEmptyWithoutAnImageAndRefusesAStateOfAnotherDescriptionOrSize) {
  std::vector<std::uint8_t> image;
  Sample saved{2.5, 7, {1, 2, 3}, -9, -123456789012345, 0.25f};
  {
    Driver d("save");
    fsw_hal h;
    ASSERT_EQ(HalOpen(d.name(), &h), "ok");
    ASSERT_EQ(Register(&h, &saved, sizeof saved, kSample, kSampleFields), "ok");
    char err[256] = "x";
    EXPECT_EQ(fsw_cds_restore(&h, err, sizeof err), FSW_EMPTY) << "a cold start";
    EXPECT_STREQ(err, "");
    d.mem().RaiseInterrupt();
    ASSERT_EQ(fsw_wait_interrupt(&h, 1'000'000'000, nullptr), FSW_OK);
    fsw_ack(&h);
    image = d.mem().SaveImage();
    fsw_close(&h);
  }
  auto restore = [&](const std::vector<std::uint8_t>& img, const fsw_cds_field* f, std::uint32_t n,
                     Sample* into) {
    Driver d("load");
    const core::Status s = d.mem().LoadImage(img);
    EXPECT_TRUE(s.ok()) << s.message();
    fsw_hal h;
    EXPECT_EQ(HalOpen(d.name(), &h), "ok");
    EXPECT_EQ(Register(&h, into, sizeof *into, f, n), "ok");
    char err[512];
    const int r = fsw_cds_restore(&h, err, sizeof err);
    const std::string out = r == FSW_OK ? "ok" : r == FSW_EMPTY ? "empty" : err;
    if (r == FSW_OK) {
      EXPECT_FALSE(d.mem().cds().restore_pending()) << "taken";
      EXPECT_EQ(fsw_cds_restore(&h, err, sizeof err), FSW_EMPTY) << "once";
    } else if (r == FSW_ERROR) {
      EXPECT_TRUE(d.mem().cds().restore_pending()) << "left for a program that can take it";
    }
    fsw_close(&h);
    return out;
  };
  Sample got{};
  ASSERT_EQ(restore(image, kSample, kSampleFields, &got), "ok");
  EXPECT_EQ(std::memcmp(&got.d, &saved.d, sizeof got.d), 0);
  EXPECT_EQ(got.u, saved.u);
  EXPECT_EQ(std::memcmp(got.b, saved.b, 3), 0);
  EXPECT_EQ(got.s, saved.s);
  EXPECT_EQ(got.i, saved.i);
  EXPECT_EQ(got.f, saved.f);

  // Another description (a member renamed): its hash differs.
  fsw_cds_field renamed[kSampleFields];
  std::copy(kSample, kSample + kSampleFields, renamed);
  renamed[1].name = "v";
  Sample untouched{};
  untouched.u = 99;
  EXPECT_EQ(
      restore(image, renamed, kSampleFields, &untouched),
      fmt::format("fsw_cds_restore: description hash {:#018x} (expected {:#018x}): the state was saved by "
                  "another program or another version of it",
                  fsw_cds_description_hash(kSample, kSampleFields),
                  fsw_cds_description_hash(renamed, kSampleFields)));
  EXPECT_EQ(untouched.u, 99u) << "the struct is left as it was";
  // The same description, another byte count in the header.
  std::vector<std::uint8_t> bad = image;
  StoreBe32(bad.data() + TEST_RIG_RMEM_CDS_OFFSET + cds::kBytes, 40);
  EXPECT_EQ(restore(bad, kSample, kSampleFields, &untouched),
            "fsw_cds_restore: the stored state is 40 bytes (expected 36)");
  // Taken while the HAL was writing it (odd sequence word).
  bad = image;
  StoreBe32(bad.data() + TEST_RIG_RMEM_CDS_OFFSET + cds::kSeq, 3);
  EXPECT_EQ(
      restore(bad, kSample, kSampleFields, &untouched),
      "fsw_cds_restore: the CDS holds no complete state (sequence 3, flags 0x3): the image was taken while "
      "it was written");
  // An image whose program never acknowledged has nothing to restore.
  bad = image;
  StoreBe32(bad.data() + TEST_RIG_RMEM_CDS_OFFSET + cds::kFlags, 0);
  EXPECT_EQ(restore(bad, kSample, kSampleFields, &untouched), "empty");
}

TEST(CdsHal, RegisterChecksTheDescription) {
  Driver d("register");
  fsw_hal h;
  ASSERT_EQ(HalOpen(d.name(), &h), "ok");
  Sample s{};
  // A member left out: more than padding between two described ones, or at the end.
  const fsw_cds_field gap[] = {kSample[0], kSample[2], kSample[3], kSample[4], kSample[5]};
  EXPECT_EQ(
      Register(&h, &s, sizeof s, gap, 5),
      "fsw_cds_register: 'state': bytes [8, 12) before 'b' are not described (a member missing from the "
      "description?)");
  EXPECT_EQ(
      Register(&h, &s, sizeof s, kSample, kSampleFields - 1),
      "fsw_cds_register: 'state': bytes [32, 40) at the end are not described (a member missing from the "
      "description?)");
  const fsw_cds_field twice[] = {kSample[0], kSample[1], kSample[1], kSample[2],
                                 kSample[3], kSample[4], kSample[5]};
  EXPECT_EQ(
      Register(&h, &s, sizeof s, twice, 7),
      "fsw_cds_register: 'state.u': at byte 8, before the end of the member listed before it (12): list "
      "members in order, without overlaps");
  fsw_cds_field past[kSampleFields];
  std::copy(kSample, kSample + kSampleFields, past);
  past[5].count = 3;
  EXPECT_EQ(Register(&h, &s, sizeof s, past, kSampleFields),
            "fsw_cds_register: 'state.f': bytes [32, 44) run past the 40-byte struct");
  past[5].count = 1;
  past[5].type = 0x77;
  EXPECT_EQ(Register(&h, &s, sizeof s, past, kSampleFields),
            "fsw_cds_register: 'state.f': unknown type 0x77");
  // Bigger than the region.
  std::vector<double> big(200);
  const fsw_cds_field all[] = {{"all", 0, FSW_CDS_F64, 200, nullptr, 0, 0}};
  EXPECT_EQ(Register(&h, big.data(), 1600, all, 1),
            "fsw_cds_register: the state's stored form is 1600 bytes, the CDS region holds 992");
  fsw_close(&h);
  // An interface without a CDS region.
  Layout none = Rig();
  none.name = "nocds";
  none.cds = {};
  const std::string name = fmt::format("/fast.cds{}.none.rmem", getpid());
  shm_unlink(name.c_str());
  auto m = ReflectiveMemory::Create(none, name);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(HalOpen(name, &h, none), "ok");
  EXPECT_EQ(Register(&h, &s, sizeof s, kSample, kSampleFields),
            "fsw_cds_register: the interface has no CDS region (cds: in its file)");
  fsw_close(&h);
}

// ---- the simulator's images

TEST(CdsImage, SaveImageLeavesOutTheOwnerAndLoadImageChecksSizeHashAndFreshness) {
  Driver d("image");
  d.mem().SetSclk(123456789, 42);
  for (int i = 0; i < 3; ++i) d.mem().RaiseInterrupt();
  d.mem().WriteU32(off::kAck, 2);
  const std::vector<std::uint8_t> img = d.mem().SaveImage();
  ASSERT_EQ(img.size(), Rig().size);
  for (std::uint32_t o :
       {off::kMagic, off::kVersion, off::kOwnerPid, off::kOwnerStart, off::kRunState, off::kFswPid})
    EXPECT_EQ(LoadBe32(img.data() + o), 0u) << o;
  EXPECT_EQ(LoadBe64(img.data() + off::kLayoutHash), Rig().Hash());
  EXPECT_EQ(LoadBe32(img.data() + off::kCdsOffset), Rig().cds.offset);
  EXPECT_EQ(LoadBe32(img.data() + off::kIrq), 3u);

  Driver fresh("image2");
  const std::string who = fmt::format("reflective memory '{}'", fresh.name());
  EXPECT_EQ(fresh.mem().LoadImage(std::span(img).first(100)).message(),
            who + ": image of 100 bytes (expected 4096)");
  std::vector<std::uint8_t> other = img;
  StoreBe64(other.data() + off::kLayoutHash, 0x1234);
  EXPECT_EQ(fresh.mem().LoadImage(other).message(),
            fmt::format(
                "{}: image layout hash 0x0000000000001234 (expected {:#018x}): taken from another interface",
                who, Rig().Hash()));
  ASSERT_TRUE(fresh.mem().LoadImage(img).ok());
  const BlockCounters c = fresh.mem().counters();
  EXPECT_EQ(c.interrupts, 3u);
  EXPECT_EQ(c.acknowledged, 2u);
  EXPECT_EQ(c.sclk_ns, 123456789);
  EXPECT_EQ(c.sclk_tick, 42);
  EXPECT_EQ(fresh.mem().RaiseInterrupt(), 4u) << "the counters go on from the image";
  EXPECT_EQ(fresh.mem().ReadU32(off::kMagic), kMagic) << "the block's own identity stays";
  EXPECT_FALSE(fresh.mem().cds().restore_pending()) << "no state was saved: a cold start";
  // Once a program has opened the block it is too late.
  fsw_hal h;
  ASSERT_EQ(HalOpen(fresh.name(), &h), "ok");
  EXPECT_EQ(
      fresh.mem().LoadImage(img).message(),
      fmt::format("{}: flight software (pid {}) has opened the block: load the image first", who, getpid()));
  fsw_close(&h);
}

TEST(CdsImage, AProgramOnALoadedBlockWaitsForTheNextInterrupt) {
  Driver d("baseline");
  for (int i = 0; i < 5; ++i) d.mem().RaiseInterrupt();
  d.mem().WriteU32(off::kAck, 5);
  const std::vector<std::uint8_t> img = d.mem().SaveImage();
  Driver fresh("baseline2");
  ASSERT_TRUE(fresh.mem().LoadImage(img).ok());
  fsw_hal h;
  ASSERT_EQ(HalOpen(fresh.name(), &h), "ok");
  std::uint32_t irq = 0;
  EXPECT_EQ(fsw_wait_interrupt(&h, 0, &irq), FSW_TIMEOUT) << "interrupt 5 was handled before the image";
  EXPECT_EQ(fresh.mem().RaiseInterrupt(), 6u);
  ASSERT_EQ(fsw_wait_interrupt(&h, 1'000'000'000, &irq), FSW_OK);
  EXPECT_EQ(irq, 6u);
  EXPECT_EQ(h.overruns, 0u) << "none missed";
  fsw_ack(&h);
  EXPECT_EQ(fresh.mem().acknowledged(), 6u);
  fsw_close(&h);
}

// ---- a program's state across a restart, bit for bit

FswLaunch Probe(FswMode mode) {
  FswLaunch l;
  l.name = "cds_probe";
  l.mode = mode;
  l.entry = &cds_probe_main;
  l.program = FSW_CDS_PROBE;
  return l;
}

FswLaunch RateDamping(FswMode mode) {
  FswLaunch l;
  l.name = "rate_damping";
  l.mode = mode;
  l.entry = &rate_damping_main;
  l.program = FSW_RATE_DAMPING;
  l.args = {"--interface", "test_rig", "--gain", "20", "--hang-after", "70"};
  return l;
}

constexpr int kN = 40, kM = 60;

TEST(CdsRoundTrip, AThreadResumedFromAnImageContinuesBitForBit) {
  const auto whole = cds_driver::Uninterrupted(Probe(FswMode::kThread), kN + kM, "tw");
  const auto resumed = cds_driver::Resumed(Probe(FswMode::kThread), Probe(FswMode::kThread), kN, kM, "tr");
  ASSERT_EQ(whole.size(), resumed.size());
  for (std::size_t i = 0; i < whole.size(); ++i) EXPECT_EQ(whole[i], resumed[i]) << "cycle " << i;
  EXPECT_EQ(whole.back().messages.size(), 1u);
}

TEST(CdsRoundTrip, AProcessResumedFromAnImageContinuesBitForBitAndMixesWithThreads) {
  const auto whole = cds_driver::Uninterrupted(Probe(FswMode::kThread), kN + kM, "pw");
  const auto resumed = cds_driver::Resumed(Probe(FswMode::kProcess), Probe(FswMode::kProcess), kN, kM, "pr");
  const auto p2t = cds_driver::Resumed(Probe(FswMode::kProcess), Probe(FswMode::kThread), kN, kM, "pt");
  EXPECT_EQ(whole, resumed);
  EXPECT_EQ(whole, p2t);
}

TEST(CdsRoundTrip, ARestartWithoutTheStateWouldNotContinue) {
  // The comparison above means something: a fresh program on a fresh block starts over.
  const auto whole = cds_driver::Uninterrupted(Probe(FswMode::kThread), kN + kM, "cw");
  Driver d("cold");
  std::vector<CycleOutput> out;
  d.StartFsw(Probe(FswMode::kThread));
  d.Run(kN, kN + kM, &out);
  EXPECT_EQ(d.StopFsw(), 0);
  EXPECT_NE(out.front(), whole[kN]);
}

TEST(CdsRoundTrip, RateDampingKeepsItsCountOfHandledInterrupts) {
  // --hang-after 70: it stops acknowledging after 70 interrupts in all, restarted or not.
  const auto whole = cds_driver::Uninterrupted(RateDamping(FswMode::kThread), 70, "rw");
  const auto resumed =
      cds_driver::Resumed(RateDamping(FswMode::kThread), RateDamping(FswMode::kProcess), 50, 20, "rr");
  EXPECT_EQ(whole, resumed);
  std::vector<std::uint8_t> img;
  (void)cds_driver::Resumed(RateDamping(FswMode::kThread), RateDamping(FswMode::kThread), 50, 20, "rh", &img);
  Driver d("rhang");
  ASSERT_TRUE(d.mem().LoadImage(img).ok());
  d.StartFsw(RateDamping(FswMode::kThread));
  std::vector<CycleOutput> out;
  d.Run(50, 70, &out);  // 20 more: 70 handled
  const std::uint32_t irq = d.mem().RaiseInterrupt();
  EXPECT_FALSE(d.mem().WaitAck(irq, 300'000'000, WaitMode::kBlocking)) << "the 71st is not acknowledged";
  EXPECT_EQ(d.StopFsw(), 0);
}

TEST(CdsRoundTrip, AProgramOfAnotherDescriptionRefusesTheState) {
  std::vector<std::uint8_t> img;
  (void)cds_driver::Resumed(Probe(FswMode::kThread), Probe(FswMode::kThread), 5, 1, "m", &img);
  Driver d("mismatch");
  ASSERT_TRUE(d.mem().LoadImage(img).ok());
  FswLaunch l = Probe(FswMode::kThread);
  l.args = {"--mismatch"};
  d.StartFsw(l);
  ASSERT_TRUE(d.fsw()->Wait(10'000'000'000));
  EXPECT_EQ(d.fsw()->exit_code(), 1) << "it leaves with the message rather than run on a wrong state";
  EXPECT_EQ(d.mem().acknowledged(), 5u) << "nothing handled";
}

// The formation programs on synthetic sensors (every sensor block sampled every cycle), their
// command and telemetry blocks and ISC messages compared: every piece of state that survives a
// cycle must be in the registered struct for these to agree.
FswLaunch Formation(const char* program, FswMode mode, std::vector<std::string> args) {
  FswLaunch l;
  l.name = program;
  l.mode = mode;
  l.entry = std::string(program) == "fct_formation" ? &fct_formation_main : &tpf_formation_main;
  l.program = std::string(program) == "fct_formation" ? FSW_FCT_FORMATION : FSW_TPF_FORMATION;
  l.args = std::move(args);
  return l;
}

const std::vector<std::string> kFctLeader = {"--interface", "fct_robot",
                                             "--id",        "0",
                                             "--count",     "3",
                                             "--rti-hz",    "20",
                                             "--leader",    "0",
                                             "--centre",    "0,0,0",
                                             "--slot",      "0:0.4,0,0",
                                             "--slot",      "1:-0.2,0.35,0",
                                             "--slot",      "2:-0.2,-0.35,0",
                                             "--manoeuvre", "rotate:3:4:30"};
const std::vector<std::string> kTpfCollector = {
    "--interface", "tpf",     "--id",     "1",        "--count",     "2",
    "--rti-hz",    "10",      "--leader", "0",        "--centre",    "0,0,0",
    "--slot",      "0:0,0,0", "--slot",   "1:20,0,0", "--manoeuvre", "rotate:5:10:20"};

// Cycles [n, n + m) of a program started afresh at cycle n (no image).
std::vector<CycleOutput> ColdFrom(const FswLaunch& launch, const Layout& l, int n, int m, int tick_ms,
                                  const std::string& tag) {
  Driver d(tag, l);
  std::vector<CycleOutput> out;
  d.StartFsw(launch);
  d.Run(n, n + m, &out, tick_ms);
  EXPECT_EQ(d.StopFsw(), 0);
  return out;
}

TEST(CdsRoundTrip, FctFormationResumedContinuesBitForBit) {
  const Layout& l = cds_driver::Interface("fct_robot");
  constexpr int n = 150, m = 150;  // 50 ms apart: 7.5 s, then 7.5 s (pings, the manoeuvre)
  const auto whole =
      cds_driver::Uninterrupted(Formation("fct_formation", FswMode::kThread, kFctLeader), n + m, "fw", l, 50);
  std::vector<std::uint8_t> img;
  const auto resumed =
      cds_driver::Resumed(Formation("fct_formation", FswMode::kThread, kFctLeader),
                          Formation("fct_formation", FswMode::kProcess, kFctLeader), n, m, "fr", &img, l, 50);
  ASSERT_EQ(whole.size(), resumed.size());
  std::size_t messages = 0;
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i], resumed[i]) << "cycle " << i;
    messages += whole[i].messages.size();
  }
  EXPECT_GT(messages, 10u) << "the leader pings its followers";
  EXPECT_EQ(ReflectiveMemory::CdsOf(l, img).bytes, 9264u);
  EXPECT_NE(ColdFrom(Formation("fct_formation", FswMode::kThread, kFctLeader), l, n, m, 50, "fc"),
            std::vector<CycleOutput>(whole.begin() + n, whole.end()))
      << "a program started afresh at cycle n does not continue the same";
}

TEST(CdsRoundTrip, TpfFormationResumedContinuesBitForBit) {
  const Layout& l = cds_driver::Interface("tpf");
  constexpr int n = 120, m = 120;  // 100 ms apart
  const auto whole = cds_driver::Uninterrupted(Formation("tpf_formation", FswMode::kThread, kTpfCollector),
                                               n + m, "gw", l, 100);
  std::vector<std::uint8_t> img;
  const auto resumed = cds_driver::Resumed(Formation("tpf_formation", FswMode::kProcess, kTpfCollector),
                                           Formation("tpf_formation", FswMode::kThread, kTpfCollector), n, m,
                                           "gr", &img, l, 100);
  ASSERT_EQ(whole.size(), resumed.size());
  std::size_t messages = 0;
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i], resumed[i]) << "cycle " << i;
    messages += whole[i].messages.size();
  }
  EXPECT_GT(messages, 10u) << "the collector pings its leader";
  EXPECT_EQ(ReflectiveMemory::CdsOf(l, img).bytes, 3232u);
  EXPECT_NE(ColdFrom(Formation("tpf_formation", FswMode::kThread, kTpfCollector), l, n, m, 100, "gc"),
            std::vector<CycleOutput>(whole.begin() + n, whole.end()))
      << "a program started afresh at cycle n does not continue the same";
}

}  // namespace
}  // namespace fast::rmem
