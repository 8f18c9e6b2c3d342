// scenarios/fct.yaml as `fast run` runs it: embedded lockstep and `--processes` lockstep
// (one spacecraft process and one flight-software process per robot, the HYDRA server in
// `fast run`) give the same telemetry_sha256; two embedded runs with one seed give the same; another
// seed gives another. The first 60 s: acquisition and three clock-sync rounds (20, 40, 60 s) with
// the flight software's ISC traffic; the 30 minutes belong to the benchmark. The same for links
// with a data rate (radio.yaml).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

fs::path Dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("fct_digest_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Runs `fast run SCENARIO --duration 60 --out DIR EXTRA` (scenarios/fct.yaml by default); the
// summary's digest.
std::string Digest(const fs::path& out, const std::string& extra,
                   const std::string& scenario = FCT_SCENARIOS "/fct.yaml") {
  const std::string cmd = std::string(FAST_EXECUTABLE) + " run " + scenario + " --duration 60 --out " +
                          out.string() + " " + extra + " > " + out.string() + ".log 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << cmd << "\n" << Slurp(out.string() + ".log");
  const std::string s = Slurp(out / "summary.json");
  const std::string key = "\"telemetry_sha256\": \"";
  const auto at = s.find(key);
  EXPECT_NE(at, std::string::npos) << s;
  if (at == std::string::npos) return "";
  const std::string d = s.substr(at + key.size(), 64);
  // The end-of-run table printed the same digest.
  EXPECT_NE(Slurp(out.string() + ".log").find("telemetry_sha256 " + d), std::string::npos);
  return d;
}

TEST(FctDigest, EmbeddedAndProcessesLockstepGiveOneDigestAndTheSeedDecidesIt) {
  const fs::path dirs[] = {Dir("embedded"), Dir("again"), Dir("processes"), Dir("seed")};
  const std::string embedded = Digest(dirs[0], "");
  const std::string again = Digest(dirs[1], "--threads 2");
  const std::string processes = Digest(dirs[2], "--processes --fsw-processes");
  const std::string other = Digest(dirs[3], "--seed 2006");
  ASSERT_EQ(embedded.size(), 64u);
  EXPECT_EQ(again, embedded);
  EXPECT_EQ(processes, embedded);
  EXPECT_NE(other, embedded);
  // The runs did something: the flight software exchanged clock-sync messages (322 in 60 s).
  const std::string s = Slurp(dirs[0] / "summary.json");
  EXPECT_NE(s.find("\"isc\": {\"sent\": 322,"), std::string::npos) << s;
  EXPECT_NE(Slurp(dirs[2].string() + ".log").find("robot3"), std::string::npos);
  for (const auto& d : dirs) {
    fs::remove_all(d);
    fs::remove(d.string() + ".log");
  }
}

// Links with a data rate (radio.yaml: 2400 bps, a 256-byte queue below the clock-sync traffic):
// the transmitter and queue decide the same on two threads and across processes.
TEST(FctDigest, DataRateLinksGiveOneDigestEmbeddedOnTwoThreadsAndAsProcesses) {
  const std::string radio = FCT_TESTDATA "/radio.yaml";
  const fs::path dirs[] = {Dir("radio"), Dir("radio_threads"), Dir("radio_processes")};
  const std::string embedded = Digest(dirs[0], "", radio);
  ASSERT_EQ(embedded.size(), 64u);
  EXPECT_EQ(Digest(dirs[1], "--threads 2", radio), embedded);
  EXPECT_EQ(Digest(dirs[2], "--processes --fsw-processes", radio), embedded);
  // Messages waited on the air and the full queue dropped some (no other loss on these links), in
  // the split run as in the embedded one.
  const std::string isc = "\"isc\": {\"sent\": 145, \"delivered\": 130, \"dropped\": 15}";
  for (const fs::path& d : {dirs[0], dirs[2]})
    EXPECT_NE(Slurp(d / "summary.json").find(isc), std::string::npos) << Slurp(d / "summary.json");
  for (const auto& d : dirs) {
    fs::remove_all(d);
    fs::remove(d.string() + ".log");
  }
}

}  // namespace
