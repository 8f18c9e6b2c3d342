// The critical data store across processors: the CDS test program (fsw/tests/cds_probe.c) from
// the host build and from the PowerPC build (32-bit big-endian, under qemu-ppc).
//   - the same cycles give the same CDS bytes from both: the stored form is the interface's byte
//     order, not the processor's, and its layout the description's, not the compiler's;
//   - a host image resumed by the PowerPC program, and a PowerPC image by the host program, give
//     the outputs of one uninterrupted host run bit for bit: the probe, fct_formation and
//     tpf_formation (fsw-ppc).
// Label ppc. Skipped only when this build has no PowerPC flight software (no cross compiler) or
// there is no qemu-ppc.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <string>
#include <vector>

#include "cds_driver.h"
#include "fast/rmem/memory.h"
#include "fct_formation.h"
#include "tpf_formation.h"

extern "C" int cds_probe_main(int argc, char** argv);

namespace fast::rmem {
namespace {

using cds_driver::CycleOutput;
using cds_driver::Driver;
using cds_driver::Rig;

const std::string kPpcDir = FAST_FSW_PPC_DIR;
const std::string kQemu = FAST_QEMU_PPC;

std::string Unavailable() {
  if (!FAST_FSW_PPC_BUILT) return "this build has no PowerPC flight software (no powerpc-linux-gnu-gcc)";
  if (kQemu.empty() || ::access(kQemu.c_str(), X_OK) != 0) return "no qemu-ppc (package qemu-user)";
  if (::access((kPpcDir + "/cds_probe").c_str(), X_OK) != 0) return "no PowerPC cds_probe (build fsw_ppc)";
  return "";
}

#define SKIP_WITHOUT_PPC()                                                        \
  do {                                                                            \
    if (const std::string why = Unavailable(); !why.empty()) GTEST_SKIP() << why; \
  } while (0)

FswLaunch Native() {
  FswLaunch l;
  l.name = "cds_probe";
  l.mode = FswMode::kThread;
  l.entry = &cds_probe_main;
  return l;
}

FswLaunch PowerPc() {
  FswLaunch l;
  l.name = "cds_probe (PowerPC)";
  l.mode = FswMode::kProcess;
  l.program = kQemu;
  l.args = {"-cpu", "750", kPpcDir + "/cds_probe"};
  return l;
}

constexpr int kN = 30, kM = 30;

// The CDS region of an image, header and stored state.
std::vector<std::uint8_t> CdsBytes(const std::vector<std::uint8_t>& image) {
  const CdsHeader h = ReflectiveMemory::CdsOf(Rig(), image);
  const auto* p = image.data() + Rig().cds.offset;
  return {p, p + cds::kHeaderBytes + h.bytes};
}

TEST(CdsPowerPc, TheSameStateGivesTheSameCdsBytesFromBothBuilds) {
  SKIP_WITHOUT_PPC();
  std::vector<std::vector<std::uint8_t>> cds;
  std::vector<std::vector<CycleOutput>> outputs;
  for (const FswLaunch& l : {Native(), PowerPc()}) {
    Driver d(l.mode == FswMode::kThread ? "bn" : "bp");
    std::vector<CycleOutput> out;
    d.StartFsw(l);
    d.Run(0, kN, &out);
    cds.push_back(CdsBytes(d.mem().SaveImage()));
    EXPECT_EQ(d.StopFsw(), 0) << l.name;
    outputs.push_back(std::move(out));
  }
  ASSERT_GT(cds[0].size(), cds::kHeaderBytes);
  EXPECT_EQ(cds[0], cds[1]) << "host and PowerPC store the same bytes";
  EXPECT_EQ(outputs[0], outputs[1]) << "and compute the same outputs";
  std::printf("[measured] cds_probe state after %d cycles: %zu bytes stored, identical from both builds\n",
              kN, cds[0].size() - cds::kHeaderBytes);
}

TEST(CdsPowerPc, AHostImageResumesOnPowerPcAndBack) {
  SKIP_WITHOUT_PPC();
  const auto whole = cds_driver::Uninterrupted(Native(), kN + kM, "xw");
  const auto to_ppc = cds_driver::Resumed(Native(), PowerPc(), kN, kM, "xp");
  const auto to_host = cds_driver::Resumed(PowerPc(), Native(), kN, kM, "xh");
  ASSERT_EQ(whole.size(), to_ppc.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i], to_ppc[i]) << "host then PowerPC, cycle " << i;
    EXPECT_EQ(whole[i], to_host[i]) << "PowerPC then host, cycle " << i;
  }
}

// A formation program natively (a thread) or from fsw-ppc under qemu-ppc.
FswLaunch Formation(const std::string& program, bool ppc, const std::vector<std::string>& args) {
  FswLaunch l;
  l.name = program;
  l.args = args;
  if (ppc) {
    l.mode = FswMode::kProcess;
    l.program = kQemu;
    l.args.insert(l.args.begin(), {"-cpu", "750", kPpcDir + "/fsw-ppc", program});
  } else {
    l.mode = FswMode::kThread;
    l.entry = program == "fct_formation" ? &fct_formation_main : &tpf_formation_main;
  }
  return l;
}

void FormationAcrossProcessors(const std::string& program, const std::string& iface,
                               const std::vector<std::string>& args, int n, int m, int tick_ms) {
  const Layout& l = cds_driver::Interface(iface);
  const auto whole =
      cds_driver::Uninterrupted(Formation(program, false, args), n + m, program + "w", l, tick_ms);
  const auto to_ppc = cds_driver::Resumed(Formation(program, false, args), Formation(program, true, args), n,
                                          m, program + "p", nullptr, l, tick_ms);
  const auto to_host = cds_driver::Resumed(Formation(program, true, args), Formation(program, false, args), n,
                                           m, program + "h", nullptr, l, tick_ms);
  ASSERT_EQ(whole.size(), to_ppc.size());
  ASSERT_EQ(whole.size(), to_host.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i], to_ppc[i]) << program << ": host then PowerPC, cycle " << i;
    EXPECT_EQ(whole[i], to_host[i]) << program << ": PowerPC then host, cycle " << i;
  }
}

TEST(CdsPowerPc, FctFormationResumesAcrossProcessors) {
  SKIP_WITHOUT_PPC();
  FormationAcrossProcessors("fct_formation", "fct_robot", {"--interface", "fct_robot",
                                                           "--id",        "0",
                                                           "--count",     "3",
                                                           "--rti-hz",    "20",
                                                           "--leader",    "0",
                                                           "--centre",    "0,0,0",
                                                           "--slot",      "0:0.4,0,0",
                                                           "--slot",      "1:-0.2,0.35,0",
                                                           "--slot",      "2:-0.2,-0.35,0",
                                                           "--manoeuvre", "rotate:3:4:30"},
                            100, 100, 50);
}

TEST(CdsPowerPc, TpfFormationResumesAcrossProcessors) {
  SKIP_WITHOUT_PPC();
  FormationAcrossProcessors(
      "tpf_formation", "tpf",
      {"--interface", "tpf", "--id", "1", "--count", "2", "--rti-hz", "10", "--leader", "0", "--centre",
       "0,0,0", "--slot", "0:0,0,0", "--slot", "1:20,0,0", "--manoeuvre", "rotate:5:10:20"},
      80, 80, 100);
}

}  // namespace
}  // namespace fast::rmem
