// The flight software built for the flight processor: the PowerPC build of fsw/ (static
// 32-bit big-endian executables, cmake/FswPpc.cmake) run under qemu-ppc against this process's
// reflective memory.
//   - byte order: 0x01020304 written by the simulator's side, read by the HAL of the host build
//     and of the PowerPC build; 0x01020304 written by each, the bytes in memory 01 02 03 04;
//   - the attitude loop of closed_loop_test.cc closed by rate_damping on PowerPC: the
//     rate falls as the sampled loop predicts, and the telemetry is the native thread's bit for bit;
//   - a PowerPC flight-software process killed mid-run is detected and reported like a native one.
// Label ppc. Skipped only when this build has no PowerPC flight software (no cross compiler) or
// there is no qemu-ppc.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "closed_loop_rig.h"
#include "fast/rmem/memory.h"
#include "test_rig_rmem.h"

namespace fast::rmem {
namespace {

using namespace rig;  // closed_loop_rig.h

const std::string kPpcDir = FAST_FSW_PPC_DIR;
const std::string kQemu = FAST_QEMU_PPC;

// "" when the PowerPC tests can run, else why not.
std::string Unavailable() {
  if (!FAST_FSW_PPC_BUILT) return "this build has no PowerPC flight software (no powerpc-linux-gnu-gcc)";
  if (kQemu.empty() || ::access(kQemu.c_str(), X_OK) != 0) return "no qemu-ppc (package qemu-user)";
  return "";
}

#define SKIP_WITHOUT_PPC()                                                        \
  do {                                                                            \
    if (const std::string why = Unavailable(); !why.empty()) GTEST_SKIP() << why; \
  } while (0)

// Runs a command; its standard output and exit status.
std::string Capture(const std::string& command, int* status) {
  std::string out;
  std::FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) return out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int st = ::pclose(p);
  *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

// Launches rate_damping from the PowerPC build under qemu-ppc: the same arguments.
void OnPowerPc(FswLaunch& l) {
  l.mode = FswMode::kProcess;
  std::vector<std::string> a = {"-cpu", "750", kPpcDir + "/fsw-ppc", "rate_damping"};
  a.insert(a.end(), l.args.begin(), l.args.end());
  l.program = kQemu;
  l.args = a;
}

TEST(PowerPc, RegistersAreBigEndianFromTheSimulatorAndFromTheHostAndPowerPcBuilds) {
  SKIP_WITHOUT_PPC();
  const std::string name = fmt::format("/fast.ppctest{}.endian.rmem", getpid());
  shm_unlink(name.c_str());
  auto m = ReflectiveMemory::Create(Rig(), name);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const std::uint8_t want[4] = {0x01, 0x02, 0x03, 0x04};
  // The simulator's side: regs.word and gyro.rate_x through the field codec.
  const Block& regs = *Rig().Find("regs");
  std::vector<std::uint8_t> img(regs.size, 0);
  EncodeFieldInt(img.data(), *regs.Find("word"), 0x01020304);
  (*m)->Write(regs, img.data());
  const Block& gyro = *Rig().Find("gyro");
  img.assign(gyro.size, 0);
  EncodeField(img.data(), *gyro.Find("rate_x"), 1.0);
  (*m)->Write(gyro, img.data());
  const std::uint8_t* sim_word = (*m)->base() + TEST_RIG_REGS_OFFSET + TEST_RIG_REGS_WORD_OFFSET;
  EXPECT_EQ(std::memcmp(sim_word, want, 4), 0);

  // The flight software's side, the same source built twice: reads both, writes regs_fsw.word.
  std::uint8_t* fsw_word = (*m)->base() + TEST_RIG_REGS_FSW_OFFSET + TEST_RIG_REGS_FSW_WORD_OFFSET;
  struct Side {
    const char* what;
    std::string command, order;
  };
  const Side sides[] = {{"host build", std::string(FSW_BYTE_ORDER) + " " + name, "little-endian"},
                        {"PowerPC build under qemu-ppc",
                         kQemu + " -cpu 750 " + kPpcDir + "/fsw_byte_order " + name, "big-endian"}};
  for (const Side& s : sides) {
    std::memset(fsw_word, 0, 4);
    int status = -1;
    const std::string out = Capture(s.command, &status);
    EXPECT_EQ(status, 0) << s.what << ": " << out;
    EXPECT_EQ(out, fmt::format(
                       "fsw_byte_order: {} build, regs.word 0x01020304, gyro.rate_x 1, wrote regs_fsw.word\n",
                       s.order))
        << s.what;
    EXPECT_EQ(std::memcmp(fsw_word, want, 4), 0)
        << s.what << ": "
        << fmt::format("{:02x} {:02x} {:02x} {:02x}", fsw_word[0], fsw_word[1], fsw_word[2], fsw_word[3]);
    EXPECT_EQ((*m)->ReadU32(TEST_RIG_REGS_FSW_OFFSET + TEST_RIG_REGS_FSW_WORD_OFFSET), 0x01020304u) << s.what;
    std::printf("[measured] %s: %s", s.what, out.c_str());
  }
}

TEST(PowerPc, RateDampingOnPowerPcDampsTheRateAsTheSampledLoopPredicts) {
  SKIP_WITHOUT_PPC();
  const LoopRun p = RunLoop(FswMode::kProcess, Fault::kNone, FswLossPolicy::kSafeActuators, "ppc", OnPowerPc);
  ASSERT_EQ(p.telemetry.rows(), 101u);
  const double r = 1 - kGain * kPeriod / kInertia;
  double worst = 0;
  for (std::size_t k = 0; k <= 100; ++k) {
    const Vec3 w = std::pow(r, static_cast<double>(k)) * kW0;
    worst = std::max(worst, (RateAt(p.telemetry, k) - w).norm() / kW0.norm());
  }
  EXPECT_LT(worst, 1e-9);
  const Vec3 end = RateAt(p.telemetry, 100);
  EXPECT_NEAR(end.norm() / kW0.norm(), 0.13262, 1e-5);  // 0.98^100; e^-2 = 0.1353 would fail
  EXPECT_EQ(p.missed, 0);
  std::printf("[measured] PowerPC FSW under qemu-ppc: 101 RTIs in %.3f s, worst relative rate error %.2e\n",
              p.wall_s, worst);
  // The same source as a thread of this process: the same telemetry, bit for bit.
  const LoopRun t = RunLoop(FswMode::kThread, Fault::kNone, FswLossPolicy::kSafeActuators, "ppcref");
  EXPECT_EQ(t.telemetry.columns, p.telemetry.columns);
  EXPECT_EQ(t.telemetry.times, p.telemetry.times);
  ASSERT_EQ(t.telemetry.values.size(), p.telemetry.values.size());
  EXPECT_EQ(std::memcmp(t.telemetry.values.data(), p.telemetry.values.data(), p.telemetry.values.size() * 8),
            0);
}

TEST(PowerPc, AKilledPowerPcProcessIsDetectedAndReportedLikeANativeOne) {
  SKIP_WITHOUT_PPC();
  const LoopRun p =
      RunLoop(FswMode::kProcess, Fault::kKill, FswLossPolicy::kSafeActuators, "ppckill", OnPowerPc);
  ASSERT_EQ(p.telemetry.rows(), 101u);
  EXPECT_EQ(p.losses, 1);
  EXPECT_EQ(p.missed, 70);  // killed after tick 300: the RTIs at ticks 310..1000 find it gone
  ASSERT_EQ(p.reports.size(), 1u);
  // Word for word the native process's report (closed_loop_test.cc).
  EXPECT_EQ(
      p.reports[0],
      "spacecraft 'rig' tick 310: flight software 'rate_damping' lost (interrupt 32 not acknowledged: the "
      "program ended: killed by signal 9); actuators safed (wheel torques zero, thrusters off)");
  for (double tau : p.last_torque) EXPECT_EQ(tau, 0.0);
  EXPECT_LT(p.wall_s, 4.0) << "seen when it died, not after the 5 s acknowledgement timeout";
}

}  // namespace
}  // namespace fast::rmem
