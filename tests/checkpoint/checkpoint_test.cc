// Checkpoint and resume of whole runs, as a user does it: `fast run SCENARIO --checkpoint-every S`
// writes RUN_DIR/checkpoints/, `fast run --resume CHECKPOINT --out DIR` continues the run. A resumed
// run must end with the uninterrupted run's telemetry_sha256, events.jsonl and isc/*.csv, from any
// checkpoint, on one thread or two, with flight software as threads or processes, with one process
// per spacecraft (--processes), with CVODE, and after the first run was killed with SIGKILL; checkpoints of
// another scenario or build, or corrupt or truncated ones, are refused with their own message and change
// nothing in the run directory.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "fast_cli.h"

namespace {

namespace fs = std::filesystem;

fs::path Dir(const std::string& name) {
  return fast::testing::FreshDir("ckpt_test", name);
}
using fast::testing::Ran;
using fast::testing::Slurp;
using fast::testing::Spit;
Ran Fast(const std::string& args, const fs::path& log) {
  return fast::testing::RunFast(args, log);
}

std::string Digest(const fs::path& out) {
  const std::string s = Slurp(out / "summary.json");
  const std::string key = "\"telemetry_sha256\": \"";
  const auto at = s.find(key);
  return at == std::string::npos ? std::string("none") : s.substr(at + key.size(), 64);
}

// What must be equal between an uninterrupted run and a resumed one: the digest, the events, the
// ISC records, and every telemetry file but for its wall-clock column.
std::map<std::string, std::string> Outputs(const fs::path& out) {
  std::map<std::string, std::string> m;
  m["telemetry_sha256"] = Digest(out);
  m["events.jsonl"] = Slurp(out / "events.jsonl");
  if (fs::exists(out / "isc"))
    for (const auto& e : fs::directory_iterator(out / "isc"))
      m["isc/" + e.path().filename().string()] = Slurp(e.path());
  return m;
}

// Each output the same, named when it is not (without printing whole files).
void ExpectSame(const std::map<std::string, std::string>& got, const std::map<std::string, std::string>& want,
                const std::string& what) {
  ASSERT_EQ(want.at("telemetry_sha256").size(), 64u) << what;
  for (const auto& [k, v] : want) {
    const auto it = got.find(k);
    if (it == got.end()) {
      ADD_FAILURE() << what << ": no " << k;
      continue;
    }
    if (it->second == v) continue;
    std::size_t at = 0;
    while (at < v.size() && at < it->second.size() && v[at] == it->second[at]) ++at;
    ADD_FAILURE() << what << ": " << k << " differs from byte " << at << " (" << it->second.size()
                  << " bytes, " << v.size() << " wanted)"
                  << (k == "telemetry_sha256" ? ": " + it->second + " not " + v : "");
  }
  EXPECT_EQ(got.size(), want.size()) << what;
}

std::vector<fs::path> Checkpoints(const fs::path& run) {
  std::vector<fs::path> v;
  if (!fs::exists(run / "checkpoints")) return v;
  for (const auto& e : fs::directory_iterator(run / "checkpoints"))
    if (e.path().extension() == ".ckpt") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

const std::string kFct = std::string(FAST_SCENARIOS) + "/fct.yaml";

// fct.yaml for 45 s: acquisition, two clock-sync rounds (20, 40 s) with their ISC traffic.
struct FctRuns : ::testing::Test {
  static void SetUpTestSuite() {
    plain_ = new fs::path(Dir("plain"));
    const Ran r = Fast("run " + kFct + " --duration 45 --out " + plain_->string(), plain_->string() + ".log");
    ASSERT_EQ(r.code, 0) << r.log;
  }
  static void TearDownTestSuite() {
    delete plain_;
    plain_ = nullptr;
  }
  static fs::path* plain_;
};
fs::path* FctRuns::plain_ = nullptr;

// A checkpointed run of fct.yaml (45 s, every 10 s) with `extra`, then a resume from each of its
// checkpoints at 10, 20 and 30 s with `resume_extra`: every one ends as the plain run did.
void CheckpointAndResume(const fs::path& plain, const std::string& name, const std::string& extra,
                         const std::string& resume_extra) {
  const fs::path run = Dir(name);
  const Ran r =
      Fast("run " + kFct + " --duration 45 --checkpoint-every 10 --out " + run.string() + " " + extra,
           run.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  const auto want = Outputs(plain);
  ExpectSame(Outputs(run), want, "the checkpointed run");
  const auto cks = Checkpoints(run);
  ASSERT_EQ(cks.size(), 4u);  // 10, 20, 30, 40 s
  // At the first 3 ms window boundary at or after 10 s.
  EXPECT_EQ(cks[0].filename(), "t0000000010002ms.ckpt");
  for (int k = 0; k < 3; ++k) {
    const fs::path out = Dir(name + "_from" + std::to_string(k));
    const Ran rr = Fast("run --resume " + cks[static_cast<std::size_t>(k)].string() + " --out " +
                            out.string() + " " + resume_extra,
                        out.string() + ".log");
    ASSERT_EQ(rr.code, 0) << rr.log;
    EXPECT_NE(rr.log.find("resumed from"), std::string::npos) << rr.log;
    ExpectSame(Outputs(out), want, "resumed from " + cks[static_cast<std::size_t>(k)].string());
  }
}

TEST_F(FctRuns, ResumedFromAnyCheckpointGivesTheUninterruptedRun) {
  CheckpointAndResume(*plain_, "one_thread", "", "");
}

TEST_F(FctRuns, WrittenOnOneThreadAndResumedOnTwo) {
  CheckpointAndResume(*plain_, "two_threads", "", "--threads 2");
}

TEST_F(FctRuns, FlightSoftwareAsProcessesSavesAndRestoresItsState) {
  CheckpointAndResume(*plain_, "fsw_processes", "--fsw-processes", "--fsw-processes");
}

TEST_F(FctRuns, FlightSoftwareThreadsStateResumesInProcesses) {
  CheckpointAndResume(*plain_, "fsw_mixed", "", "--fsw-processes");
}

// A run of one process per spacecraft (`--processes`): each process writes its own file of the
// checkpoint directory tNNNms/; `fast run --processes --resume tNNNms` starts each from its own.
TEST_F(FctRuns, ASplitRunResumesWithProcesses) {
  const fs::path run = Dir("split");
  const Ran r = Fast("run " + kFct + " --duration 45 --processes --checkpoint-every 10 --out " + run.string(),
                     run.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  const auto want = Outputs(*plain_);
  ExpectSame(Outputs(run), want, "the checkpointed split run");
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(run / "checkpoints"))
    if (e.is_directory()) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  ASSERT_EQ(dirs.size(), 4u);
  for (const auto& d : dirs)
    for (const char* name : {"robot1", "robot2", "robot3"})
      EXPECT_TRUE(fs::exists(d / (std::string(name) + ".ckpt"))) << d << " " << name;
  for (int k = 0; k < 3; ++k) {
    const fs::path out = Dir("split_from" + std::to_string(k));
    const Ran rr = Fast(
        "run --processes --resume " + dirs[static_cast<std::size_t>(k)].string() + " --out " + out.string(),
        out.string() + ".log");
    ASSERT_EQ(rr.code, 0) << rr.log;
    ExpectSame(Outputs(out), want, "split run resumed from " + dirs[static_cast<std::size_t>(k)].string());
  }
  // The embedded path refuses a split checkpoint, and an incomplete one is refused.
  const Ran e = Fast("run --resume " + dirs[0].string() + " --out " + Dir("split_embedded").string(),
                     run.string() + ".embedded.log");
  EXPECT_EQ(e.code, 2);
  EXPECT_NE(
      e.log.find(
          "the checkpoint of a split run (one file per spacecraft process): resume it with --processes"),
      std::string::npos)
      << e.log;
  fs::remove(dirs[3] / "robot3.ckpt");
  const Ran i =
      Fast("run --processes --resume " + dirs[3].string() + " --out " + Dir("split_incomplete").string(),
           run.string() + ".incomplete.log");
  EXPECT_EQ(i.code, 2);
  EXPECT_NE(i.log.find("incomplete: no robot3.ckpt (the process of 'robot3' did not write it)"),
            std::string::npos)
      << i.log;
}

TEST_F(FctRuns, AKilledRunResumesFromItsLastCheckpoint) {
  const fs::path run = Dir("killed");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string log = run.string() + ".log";
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const std::string out = run.string();
    ::execl(FAST_EXECUTABLE, FAST_EXECUTABLE, "run", kFct.c_str(), "--duration", "45", "--checkpoint-every",
            "5", "--out", out.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Kill it once it has written its fourth checkpoint, at 20 s (it is then running the next 5 s).
  const auto t0 = std::chrono::steady_clock::now();
  while (Checkpoints(run).size() < 4 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed: " << Slurp(run.string() + ".log");
  EXPECT_FALSE(fs::exists(run / "summary.json"));
  const auto cks = Checkpoints(run);
  ASSERT_GE(cks.size(), 4u);
  const fs::path out = Dir("killed_resumed");
  const Ran rr =
      Fast("run --resume " + cks.back().string() + " --out " + out.string(), out.string() + ".log");
  ASSERT_EQ(rr.code, 0) << rr.log;
  ExpectSame(Outputs(out), Outputs(*plain_), "resumed after SIGKILL");
  // In place too (no --out: the run directory of the checkpoint).
  const Ran ri = Fast("run --resume " + cks.back().string(), run.string() + ".resume.log");
  ASSERT_EQ(ri.code, 0) << ri.log;
  ExpectSame(Outputs(run), Outputs(*plain_), "resumed in place after SIGKILL");
}

TEST(Checkpoint, Formation5ResumesToTheUninterruptedRun) {
  const std::string f5 = std::string(FAST_SCENARIOS) + "/formation5.yaml";
  const fs::path plain = Dir("f5_plain"), run = Dir("f5_ckpt");
  ASSERT_EQ(Fast("run " + f5 + " --duration 12 --out " + plain.string(), plain.string() + ".log").code, 0);
  const Ran r =
      Fast("run " + f5 + " --duration 12 --checkpoint-every 3 --out " + run.string(), run.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  const auto want = Outputs(plain);
  ExpectSame(Outputs(run), want, "the checkpointed run");
  const auto cks = Checkpoints(run);
  ASSERT_EQ(cks.size(), 3u);
  for (std::size_t k = 0; k < cks.size(); ++k) {
    const fs::path out = Dir("f5_from" + std::to_string(k));
    const Ran rr = Fast("run --resume " + cks[k].string() + " --out " + out.string(), out.string() + ".log");
    ASSERT_EQ(rr.code, 0) << rr.log;
    ExpectSame(Outputs(out), want, "resumed from " + cks[k].string());
  }
}

TEST(Checkpoint, CvodeResumesToTheUninterruptedRun) {
  const std::string scen = std::string(CHECKPOINT_TESTDATA) + "/cvode.yaml";
  const fs::path plain = Dir("cvode_plain"), run = Dir("cvode_ckpt");
  ASSERT_EQ(Fast("run " + scen + " --out " + plain.string(), plain.string() + ".log").code, 0)
      << Slurp(plain.string() + ".log");
  const Ran r = Fast("run " + scen + " --checkpoint-every 2.5 --out " + run.string(), run.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  const auto want = Outputs(plain);
  ExpectSame(Outputs(run), want, "the checkpointed run");
  const auto cks = Checkpoints(run);
  ASSERT_EQ(cks.size(), 3u);  // 2.5, 5, 7.5 s of 10
  for (std::size_t k = 0; k < cks.size(); ++k) {
    const fs::path out = Dir("cvode_from" + std::to_string(k));
    const Ran rr = Fast("run --resume " + cks[k].string() + " --out " + out.string(), out.string() + ".log");
    ASSERT_EQ(rr.code, 0) << rr.log;
    ExpectSame(Outputs(out), want, "resumed from " + cks[k].string());
  }
}

// ---- refused checkpoints ----

struct Refusals : ::testing::Test {
  static void SetUpTestSuite() {
    run_ = new fs::path(Dir("refusals"));
    const Ran r = Fast("run " + kFct + " --duration 4 --checkpoint-every 2 --out " + run_->string(),
                       run_->string() + ".log");
    ASSERT_EQ(r.code, 0) << r.log;
  }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  // Every file of the run directory with its bytes.
  static std::map<std::string, std::string> Snapshot(const fs::path& d) {
    std::map<std::string, std::string> m;
    for (const auto& e : fs::recursive_directory_iterator(d))
      if (e.is_regular_file()) m[fs::relative(e.path(), d).string()] = Slurp(e.path());
    return m;
  }
  // Resumes from a copy of the first checkpoint (2 s) changed by `edit`; the message it is refused with.
  static std::string Refused(const std::string& name, const std::function<void(std::string&)>& edit) {
    const fs::path good = First();
    const fs::path bad = *run_ / "checkpoints" / (name + ".ckpt");
    std::string bytes = Slurp(good);
    edit(bytes);
    Spit(bad, bytes);
    const auto before = Snapshot(*run_);
    const fs::path out = Dir("refused_" + name);
    const Ran r = Fast("run --resume " + bad.string() + " --out " + out.string(), out.string() + ".log");
    EXPECT_EQ(r.code, 2) << r.log;
    EXPECT_EQ(Snapshot(*run_), before) << name << ": the run directory changed";
    EXPECT_FALSE(fs::exists(out)) << name << ": an output directory was made";
    fs::remove(bad);
    std::string line = r.log.substr(0, r.log.find('\n'));
    const auto at = line.find(": ", line.find(".ckpt"));  // the message after the file name
    return at == std::string::npos ? line : line.substr(at + 2);
  }
  static fs::path First() { return Checkpoints(*run_).front(); }
  static fs::path* run_;
};
fs::path* Refusals::run_ = nullptr;

// The CRC-32C the checkpoint format uses (the header's own at bytes 156-159).
std::uint32_t Crc32c(const std::string& s, std::size_t from, std::size_t n) {
  std::uint32_t c = ~0u;
  for (std::size_t i = from; i < from + n; ++i) {
    c ^= static_cast<unsigned char>(s[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
  }
  return ~c;
}
void FixHeaderCrc(std::string& s) {
  const std::uint32_t c = Crc32c(s, 0, 156);
  std::memcpy(s.data() + 156, &c, 4);
}

TEST_F(Refusals, NotACheckpoint) {
  EXPECT_EQ(Refused("magic", [](std::string& s) { s[0] = 'X'; }),
            "not a FAST checkpoint (no FASTCKPT magic)");
}

TEST_F(Refusals, AnotherFormatVersion) {
  EXPECT_EQ(Refused("version",
                    [](std::string& s) {
                      s[8] = 9;
                      FixHeaderCrc(s);
                    }),
            "format version 9, this build reads version 2");
}

TEST_F(Refusals, ACorruptHeader) {
  EXPECT_EQ(Refused("header", [](std::string& s) { s[130] ^= 1; }), "corrupt header (CRC mismatch)");
}

TEST_F(Refusals, ACorruptPayload) {
  EXPECT_EQ(Refused("payload", [](std::string& s) { s[s.size() / 2] ^= 0x10; }),
            "corrupt payload (CRC mismatch)");
}

TEST_F(Refusals, ATruncatedFile) {
  const std::string m = Refused("truncated", [](std::string& s) { s.resize(s.size() - 100); });
  EXPECT_EQ(m.rfind("truncated: ", 0), 0u) << m;
  EXPECT_NE(m.find("-byte payload"), std::string::npos) << m;
  EXPECT_EQ(Refused("short", [](std::string& s) { s.resize(100); }),
            "truncated: 100 bytes, a header alone is 160");
}

TEST_F(Refusals, AnotherBuild) {
  const std::string m = Refused("build", [](std::string& s) {
    s[52] = s[52] == 'f' ? '0' : 'f';  // a digit of the build id (header bytes 52-115)
    FixHeaderCrc(s);
  });
  EXPECT_EQ(m.rfind("written by another build of FAST (build id ", 0), 0u) << m;
}

TEST_F(Refusals, AnotherScenario) {
  const std::string m = Refused("scenario", [](std::string& s) {
    s[20] ^= 1;  // the scenario hash (header bytes 20-51)
    FixHeaderCrc(s);
  });
  EXPECT_EQ(m, "a checkpoint of another scenario (or its vehicle files changed since)") << m;
  // And a scenario given beside the checkpoint must be the checkpoint's own.
  const fs::path out = Dir("other_scenario");
  const Ran r = Fast("run " + std::string(FAST_SCENARIOS) + "/formation5.yaml --resume " + First().string() +
                         " --out " + out.string(),
                     out.string() + ".log");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.log.find("a checkpoint of another scenario"), std::string::npos) << r.log;
}

TEST_F(Refusals, AJournalShorterThanTheCheckpointNeeds) {
  const fs::path copy = Dir("journal_copy");
  fs::create_directories(copy / "checkpoints");
  fs::copy_file(First(), copy / "checkpoints" / First().filename());
  std::string j = Slurp(*run_ / "checkpoints" / "journal.bin");
  Spit(copy / "checkpoints" / "journal.bin", j.substr(0, j.size() / 2));
  const fs::path out = Dir("journal_out");
  const Ran r =
      Fast("run --resume " + (copy / "checkpoints" / First().filename()).string() + " --out " + out.string(),
           out.string() + ".log");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.log.find("the checkpoint continues"), std::string::npos) << r.log;
}

}  // namespace
