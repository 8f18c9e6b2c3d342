// Flight software on the flight processor in distributed real time: scenarios/fct-ppc.yaml (every
// robot's flight software the PowerPC build under qemu-ppc, each its own process) through `fast
// run --mode realtime --processes`, paced by this host's clock from the head node's pulses. The
// figures asserted are summary.json's: every tick counted and paced, every pulse received, the
// flight software's ISC messages delivered, its interrupts taken (a missed one is counted), and no
// qemu process or shared-memory block left. Run alone (RUN_SERIAL, label realtime).
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "fast/run/fsw_hosting.h"
#include "fast_cli.h"

namespace {

namespace fs = std::filesystem;

// Processes whose command line names `what`.
int Processes(const std::string& what) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string cmd = fast::testing::Slurp(e.path() / "cmdline");
    if (cmd.find(what) != std::string::npos) ++n;
  }
  return n;
}

int LeftoverShm() {
  return fast::testing::RunShmObjects();
}

TEST(PpcRealtime, PowerPcFlightSoftwareProcessesRunInRealTimeOverSpacecraftProcesses) {
  if (!FAST_FSW_PPC_BUILT)
    GTEST_SKIP() << "this build has no PowerPC flight software (no powerpc-linux-gnu-gcc)";
  auto tools = fast::run::FindFswPpcTools({});
  ASSERT_TRUE(tools.ok()) << tools.error().message;
  const fs::path out = fast::testing::FreshDir("ppc_realtime_test", "fct");
  const int shm_before = LeftoverShm();
  const auto r = fast::testing::RunFast(
      "run " FAST_SCENARIOS "/fct-ppc.yaml --mode realtime --processes --duration 20 --out " + out.string(),
      out.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  const YAML::Node s = YAML::LoadFile((out / "summary.json").string());
  EXPECT_EQ(s["mode"].as<std::string>(), "realtime");
  EXPECT_GE(s["wall_s"].as<double>(), 19.9);
  std::int64_t sent = 0;
  for (const auto& sc : s["spacecraft"]) {
    const std::string name = sc["name"].as<std::string>();
    EXPECT_FALSE(sc["lost"].as<bool>()) << name;
    EXPECT_TRUE(sc["fsw"].as<bool>()) << name;
    const YAML::Node rt = sc["realtime"];
    ASSERT_TRUE(rt.IsMap()) << name;
    EXPECT_EQ(rt["wakes"].as<std::int64_t>(), sc["ticks"].as<std::int64_t>()) << name;
    EXPECT_GE(sc["ticks"].as<std::int64_t>(), 20000) << name;
    // The 20 ms control cycle: 400 interrupts (401 with the one at 0 of a clock running fast); at
    // most 4 missed (measured: 1 or 2, while qemu starts the program, at load average 3.4).
    EXPECT_GE(sc["interrupts"].as<std::int64_t>(), 400) << name;
    EXPECT_LE(sc["fsw_missed_interrupts"].as<std::int64_t>(), 4) << name;
    EXPECT_GE(rt["pps"]["received"].as<std::int64_t>(), 20) << name;
    EXPECT_EQ(rt["pps"]["lost"].as<std::int64_t>(), 0) << name;
    sent += sc["messages_sent"].as<std::int64_t>();
  }
  // The flight software's ISC across the processes in 20 s (robot1 96, the others 48), all delivered.
  EXPECT_EQ(sent, 192);
  EXPECT_EQ(s["isc"]["sent"].as<std::int64_t>(), 192);
  EXPECT_EQ(s["isc"]["delivered"].as<std::int64_t>(), 192);
  EXPECT_EQ(Processes("fsw-ppc"), 0) << "a PowerPC flight-software process outlived the run";
  EXPECT_EQ(LeftoverShm(), shm_before);
  std::error_code ec;
  fs::remove_all(out, ec);
  fs::remove(out.string() + ".log", ec);
}

}  // namespace
