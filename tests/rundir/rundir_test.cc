// Run directories through `fast run` as a user runs it: the scenario name is a plain name (it is
// the default run directory runs/<name>); --out is checked before anything runs; an existing
// non-empty run directory is refused unless --overwrite, which cleans only a FAST run directory and
// never follows a link out of it; a full disk gives a clear error and no summary.json.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "fast_cli.h"

namespace {

namespace fs = std::filesystem;
using fast::testing::FreshDir;
using fast::testing::Ran;
using fast::testing::RunFast;
using fast::testing::Slurp;
using fast::testing::Spit;

// tests/rundir/two_robots.yaml written into `dir` as `file`, its vehicle paths absolute and its
// `name:` line (line 3) replaced by `name_line`.
fs::path Scenario(const fs::path& dir, const std::string& file,
                  const std::string& name_line = "name: rundir") {
  std::string s = Slurp(fs::path(RUNDIR_TESTDATA) / "two_robots.yaml");
  const std::string rel = "../../vehicles/", abs = std::string(FAST_SOURCE_DIR) + "/vehicles/";
  for (std::size_t at; (at = s.find(rel)) != std::string::npos;) s.replace(at, rel.size(), abs);
  s.replace(s.find("name: rundir"), std::string("name: rundir").size(), name_line);
  fs::create_directories(dir);
  Spit(dir / file, s);
  return dir / file;
}

std::string FirstLine(const std::string& s) {
  return s.substr(0, s.find('\n'));
}

// Every path under `dir`, relative, sorted.
std::string Listing(const fs::path& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    v.push_back(fs::relative(e.path(), dir).string());
  std::sort(v.begin(), v.end());
  std::string out;
  for (const auto& p : v) out += p + "\n";
  return out;
}

// A scenario named `../..` run without --out from work/a/b would write into work/ (and, with
// --processes, delete work/logs and work/parts): refused at the key, nothing written anywhere.
TEST(RunDir, AScenarioNameWithDotDotIsRefused) {
  const fs::path d = FreshDir("rundir_test", "dotdot");
  const fs::path file = Scenario(d, "dotdot.yaml", "name: ../..");
  fs::create_directories(d / "work/a/b");
  Spit(d / "work/logs", "a user's file\n");
  const Ran r =
      RunFast("run " + file.string() + " --processes", d / "log", "cd " + (d / "work/a/b").string() + " &&");
  EXPECT_EQ(r.code, 2) << r.log;
  EXPECT_EQ(FirstLine(r.log), file.string() +
                                  ":3:7: key 'name': expected a plain name usable as a directory name "
                                  "(runs/<name>), got '../..'")
      << r.log;
  EXPECT_EQ(Listing(d / "work"), "a\na/b\nlogs\n");
  EXPECT_EQ(Slurp(d / "work/logs"), "a user's file\n");
}

TEST(RunDir, AnAbsoluteScenarioNameIsRefused) {
  const fs::path d = FreshDir("rundir_test", "absolute");
  const fs::path target = d / "elsewhere";
  const fs::path file = Scenario(d, "absolute.yaml", "name: " + target.string());
  fs::create_directories(d / "work");
  const Ran r = RunFast("run " + file.string(), d / "log", "cd " + (d / "work").string() + " &&");
  EXPECT_EQ(r.code, 2) << r.log;
  EXPECT_EQ(FirstLine(r.log), file.string() +
                                  ":3:7: key 'name': expected a plain name usable as a directory name "
                                  "(runs/<name>), got '" +
                                  target.string() + "'")
      << r.log;
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(fs::is_empty(d / "work"));
}

// Without --out the run directory is runs/<name>, marked as FAST's.
TEST(RunDir, ThePlainNameGivesRunsSlashName) {
  const fs::path d = FreshDir("rundir_test", "plain");
  const fs::path file = Scenario(d, "plain.yaml");
  fs::create_directories(d / "work");
  const Ran r =
      RunFast("run " + file.string() + " --duration 0.5", d / "log", "cd " + (d / "work").string() + " &&");
  ASSERT_EQ(r.code, 0) << r.log;
  EXPECT_EQ(Listing(d / "work/runs/rundir"),
            ".fast-run\nevents.jsonl\nreport.html\nscenario.resolved.yaml\nsummary.json\ntelemetry\n"
            "telemetry/robot1.csv\ntelemetry/robot2.csv\n");
}

// An --out that cannot be a run directory is refused before the simulation: exit 2, the message,
// no run started (the duration would take hours; nothing is written).
TEST(RunDir, ABadOutIsRefusedBeforeTheRun) {
  const fs::path d = FreshDir("rundir_test", "badout");
  const fs::path file = Scenario(d, "s.yaml");
  Spit(d / "a-file", "x\n");
  const std::string scen = file.string() + " --duration 100000 --out ";
  {
    const Ran r = RunFast("run " + scen + (d / "a-file").string(), d / "log1");
    EXPECT_EQ(r.code, 2) << r.log;
    EXPECT_EQ(r.log,
              "fast run: run directory " + (d / "a-file").string() + ": exists and is not a directory\n");
  }
  {
    const Ran r = RunFast("run " + scen + (d / "a-file/run").string(), d / "log2");
    EXPECT_EQ(r.code, 2) << r.log;
    EXPECT_EQ(r.log, "fast run: run directory " + (d / "a-file/run").string() +
                         ": cannot create: Not a directory\n");
  }
  {
    // procfs takes no new files, whoever asks (root too).
    const Ran r = RunFast("run " + scen + "/proc/self", d / "log3");
    EXPECT_EQ(r.code, 2) << r.log;
    EXPECT_EQ(r.log.rfind("fast run: run directory /proc/self: ", 0), 0u) << r.log;
  }
  EXPECT_EQ(Slurp(d / "a-file"), "x\n");
}

// A second run into a run directory is refused (the first run's files stay as they were); with
// --overwrite the directory is cleaned first: a stale file is gone, a link out of it is removed and
// what it points to is untouched.
TEST(RunDir, AnExistingRunDirectoryIsRefusedWithoutOverwriteAndCleanedWithIt) {
  const fs::path d = FreshDir("rundir_test", "existing");
  const fs::path file = Scenario(d, "s.yaml");
  const fs::path out = d / "run";
  const std::string args = "run " + file.string() + " --duration 0.5 --out " + out.string();
  ASSERT_EQ(RunFast(args, d / "log1").code, 0);
  const std::string summary = Slurp(out / "summary.json");
  Spit(out / "stale.csv", "from another run\n");
  fs::create_directories(d / "outside");
  Spit(d / "outside/keep.txt", "a user's file\n");
  fs::create_directory_symlink(d / "outside", out / "link");
  const Ran refused = RunFast(args + " --seed 3", d / "log2");
  EXPECT_EQ(refused.code, 2) << refused.log;
  EXPECT_EQ(refused.log,
            "fast run: run directory " + out.string() +
                ": exists and is not empty (another run's files would mix with this one's): give "
                "--overwrite to replace it, or another --out\n");
  EXPECT_EQ(Slurp(out / "summary.json"), summary);
  EXPECT_TRUE(fs::exists(out / "stale.csv"));

  const Ran again = RunFast(args + " --seed 3 --overwrite", d / "log3");
  ASSERT_EQ(again.code, 0) << again.log;
  EXPECT_FALSE(fs::exists(out / "stale.csv"));
  EXPECT_FALSE(fs::exists(fs::symlink_status(out / "link")));
  EXPECT_EQ(Slurp(d / "outside/keep.txt"), "a user's file\n");
  EXPECT_NE(Slurp(out / "summary.json").find("\"seed\": 3,"), std::string::npos);
}

// --overwrite cleans only a FAST run directory: a user's directory is refused as it is, --processes
// too (which used to delete logs/ and parts/ wherever --out pointed).
TEST(RunDir, OverwriteRefusesADirectoryFastDidNotMake) {
  const fs::path d = FreshDir("rundir_test", "notfast");
  const fs::path file = Scenario(d, "s.yaml");
  const fs::path out = d / "home";
  fs::create_directories(out / "logs");
  fs::create_directories(out / "parts");
  Spit(out / "logs/mine.log", "a user's log\n");
  Spit(out / "parts/mine.txt", "a user's part\n");
  for (const char* extra : {" --overwrite", " --overwrite --processes", " --processes"}) {
    const Ran r = RunFast("run " + file.string() + " --out " + out.string() + extra, d / "log");
    EXPECT_EQ(r.code, 2) << extra << ": " << r.log;
    const std::string why =
        std::string(extra).find("overwrite") != std::string::npos
            ? ": not a FAST run directory (no .fast-run file): not cleaned; remove it yourself "
              "or give another --out\n"
            : ": exists and is not empty (another run's files would mix with this one's): "
              "give --overwrite to replace it, or another --out\n";
    EXPECT_EQ(r.log, "fast run: run directory " + out.string() + why) << extra;
  }
  EXPECT_EQ(Listing(out), "logs\nlogs/mine.log\nparts\nparts/mine.txt\n");
}

// A run directory on a full disk (a 1 MiB tmpfs in a mount namespace of our own): a first short
// run fits; a longer one with --overwrite cleans it, runs out of space and fails with the reason,
// leaving no summary.json (neither the old one nor a partial new one) and no temporary file.
TEST(RunDir, AFullDiskGivesAClearErrorAndNoSummary) {
  ASSERT_EQ(::geteuid(), 0u) << "mounting a tmpfs needs root (CI runs the tests as root)";
  const fs::path d = FreshDir("rundir_test", "fulldisk");
  const fs::path file = Scenario(d, "s.yaml");
  fs::create_directories(d / "mnt");
  const std::string fast = FAST_EXECUTABLE, m = (d / "mnt").string(), t = d.string();
  Spit(d / "script.sh",
       "set -u\n"
       "mount -t tmpfs -o size=1m tmpfs " +
           m + " || exit 90\n" + fast + " run " + file.string() + " --duration 1 --out " + m + "/run > " + t +
           "/log1 2>&1; echo $? > " + t +
           "/rc1\n"
           "cp " +
           m + "/run/summary.json " + t + "/first-summary.json\n" + fast + " run " + file.string() +
           " --duration 60 --overwrite --out " + m + "/run > " + t + "/log2 2>&1; echo $? > " + t +
           "/rc2\n"
           "(cd " +
           m + "/run && find . | sort) > " + t + "/listing\n");
  const int rc = std::system(("unshare -m --propagation private sh " + (d / "script.sh").string()).c_str());
  ASSERT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << rc;
  EXPECT_EQ(Slurp(d / "rc1"), "0\n") << Slurp(d / "log1");
  EXPECT_NE(Slurp(d / "first-summary.json").find("\"duration_s\": 1,"), std::string::npos);
  EXPECT_EQ(Slurp(d / "rc2"), "1\n") << Slurp(d / "log2");
  const std::string log2 = Slurp(d / "log2");
  EXPECT_NE(log2.find("fast run: " + m + "/run/telemetry/"), std::string::npos) << log2;
  EXPECT_NE(log2.find(": No space left on device\n"), std::string::npos) << log2;
  const std::string listing = Slurp(d / "listing");
  EXPECT_EQ(listing.find("summary.json"), std::string::npos) << listing;
  EXPECT_EQ(listing.find(".tmp"), std::string::npos) << listing;
  EXPECT_NE(listing.find("./.fast-run\n"), std::string::npos) << listing;
}

}  // namespace
