// Run directories through `fast run` as a user runs it: the scenario name is a plain name (it is
// the default run directory runs/<name>); --out is checked before anything runs; an existing
// non-empty run directory is refused unless --overwrite, which cleans only a FAST run directory and
// never follows a link out of it; a full disk gives a clear error and no summary.json. Telemetry
// streams to disk as the run goes: SIGINT or SIGTERM leaves the whole run directory up to where the
// run stopped (the telemetry of a run of that duration, byte for byte), SIGKILL leaves CSV of whole
// rows.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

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

// A number as fast writes it (shortest round trip).
std::string Shortest(double v) {
  char buf[64];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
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

// ---- interrupted runs (scenarios/fct.yaml: three robots with flight software, 10 Hz telemetry) ----

const std::string kFct = std::string(FAST_SOURCE_DIR) + "/scenarios/fct.yaml";

// `fast args...` started in the background, its output to `log`.
pid_t Start(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    static const std::string exe = FAST_EXECUTABLE;
    argv.push_back(const_cast<char*>(exe.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

// Waits (60 s at most) until `file` holds at least `bytes`; false if the process ended first.
bool WaitForBytes(pid_t pid, const fs::path& file, std::uintmax_t bytes) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < until) {
    std::error_code ec;
    if (fs::file_size(file, ec) >= bytes && !ec) return true;
    if (::waitpid(pid, nullptr, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// The exit code (or 128 + signal), waiting 60 s at most (then SIGKILL, -1).
int Reap(pid_t pid, rusage* usage = nullptr) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int status = 0;
  rusage ru{};
  while (::wait4(pid, &status, WNOHANG, &ru) == 0) {
    if (std::chrono::steady_clock::now() > until) {
      ::kill(pid, SIGKILL);
      ::wait4(pid, &status, 0, &ru);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (usage) *usage = ru;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// A number after `"key": ` in a summary.json or events line.
double Number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  return at == std::string::npos ? -1 : std::stod(json.substr(at + key.size() + 4));
}
std::string Text(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": \"");
  if (at == std::string::npos) return "";
  const auto from = at + key.size() + 5;
  return json.substr(from, json.find('"', from) - from);
}

// SIGINT or SIGTERM mid-run: exit 130 and a whole run directory: summary.json ended "interrupted"
// at the simulated time reached, an "interrupted" event, every robot's telemetry up to then (one
// row per 100 ms), and exactly the files and digest of a run of that duration.
void ExpectInterruptedRunDirectory(int sig, const std::string& name) {
  const fs::path d = FreshDir("rundir_test", name);
  const fs::path out = d / "run";
  fs::create_directories(d);
  const pid_t pid = Start({"run", kFct, "--out", out.string()}, d / "log");
  // Over 20 s simulated (rows of about 1.3 kB, 10 a second) before the signal.
  ASSERT_TRUE(WaitForBytes(pid, out / "telemetry/robot3.csv", 300'000)) << Slurp(d / "log");
  ::kill(pid, sig);
  ASSERT_EQ(Reap(pid), 130) << Slurp(d / "log");
  const std::string summary = Slurp(out / "summary.json");
  EXPECT_EQ(Text(summary, "ended"), "interrupted") << summary;
  const double at = Number(summary, "duration_s");
  EXPECT_GT(at, 20);
  EXPECT_LT(at, 1800);
  const auto at_ms = static_cast<long long>(std::llround(at * 1000));
  EXPECT_EQ(at_ms % 999, 0) << at;  // at a chunk's end (a second of whole 3 ms windows)
  EXPECT_NE(Slurp(d / "log").find("fast run: interrupted at " + Shortest(at) + " s simulated; " +
                                  out.string() + " holds the run up to then\n"),
            std::string::npos)
      << Slurp(d / "log");
  const std::string events = Slurp(out / "events.jsonl");
  EXPECT_NE(events.find("\"kind\": \"interrupted\", \"detail\": {\"at_s\": " + Shortest(at) +
                        ", \"duration_s\": 1800}}\n"),
            std::string::npos)
      << events;
  for (const char* sc : {"robot1", "robot2", "robot3"}) {
    const std::string csv = Slurp(out / "telemetry" / (std::string(sc) + ".csv"));
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + (at_ms + 99) / 100) << sc;
  }
  // The same as a run of that duration: telemetry and digest.
  const fs::path plain = d / "plain";
  const Ran r =
      RunFast("run " + kFct + " --duration " + Shortest(at) + " --out " + plain.string(), d / "plain.log");
  ASSERT_EQ(r.code, 0) << r.log;
  EXPECT_EQ(Text(Slurp(plain / "summary.json"), "telemetry_sha256"), Text(summary, "telemetry_sha256"));
  for (const char* sc : {"robot1", "robot2", "robot3"})
    EXPECT_TRUE(Slurp(plain / "telemetry" / (std::string(sc) + ".csv")) ==
                Slurp(out / "telemetry" / (std::string(sc) + ".csv")))
        << sc;
  EXPECT_EQ(Listing(out), Listing(plain));
}

TEST(RunDir, SigintLeavesTheRunDirectoryOfTheRunSoFar) {
  ExpectInterruptedRunDirectory(SIGINT, "sigint");
}

TEST(RunDir, SigtermLeavesTheRunDirectoryOfTheRunSoFar) {
  ExpectInterruptedRunDirectory(SIGTERM, "sigterm");
}

// SIGKILL mid-run: no summary.json, and each robot's CSV is its header and whole rows, every one
// with the header's number of cells.
TEST(RunDir, SigkillLeavesWholeCsvRows) {
  const fs::path d = FreshDir("rundir_test", "sigkill");
  const fs::path out = d / "run";
  fs::create_directories(d);
  const pid_t pid = Start({"run", kFct, "--out", out.string()}, d / "log");
  ASSERT_TRUE(WaitForBytes(pid, out / "telemetry/robot3.csv", 400'000)) << Slurp(d / "log");
  ::kill(pid, SIGKILL);
  ASSERT_EQ(Reap(pid), 128 + SIGKILL);
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  for (const char* sc : {"robot1", "robot2", "robot3"}) {
    const std::string csv = Slurp(out / "telemetry" / (std::string(sc) + ".csv"));
    ASSERT_FALSE(csv.empty()) << sc;
    EXPECT_EQ(csv.back(), '\n') << sc << ": the last row is not whole";
    const auto header = csv.substr(0, csv.find('\n'));
    const auto cells = std::count(header.begin(), header.end(), ',') + 1;
    EXPECT_GT(cells, 50) << header;
    std::size_t rows = 0, bad = 0;
    for (std::size_t from = csv.find('\n') + 1, nl; (nl = csv.find('\n', from)) != std::string::npos;
         from = nl + 1) {
      ++rows;
      if (std::count(csv.begin() + static_cast<std::ptrdiff_t>(from),
                     csv.begin() + static_cast<std::ptrdiff_t>(nl), ',') +
              1 !=
          cells)
        ++bad;
    }
    EXPECT_GE(rows, 300u) << sc;  // written while it ran
    EXPECT_EQ(bad, 0u) << sc;
  }
}

// --telemetry-format hdf5: telemetry/telemetry.h5 with one chunked, extendible dataset per robot,
// its columns as the members of a compound type named as the CSV header names them; h5py (Debian's
// python3-h5py) reads every value equal to the CSV run's, and telemetry_sha256 is the CSV run's.
TEST(RunDir, Hdf5TelemetryIsReadByH5pyWithTheCsvRunsValuesAndDigest) {
  const fs::path d = FreshDir("rundir_test", "hdf5");
  const fs::path file = Scenario(d, "s.yaml");
  const std::string args = "run " + file.string() + " --duration 15 --out ";
  ASSERT_EQ(RunFast(args + (d / "csv").string(), d / "log1").code, 0);
  const Ran h = RunFast(args + (d / "h5").string() + " --telemetry-format hdf5", d / "log2");
  ASSERT_EQ(h.code, 0) << h.log;
  EXPECT_EQ(Listing(d / "h5" / "telemetry"), "telemetry.h5\n");
  EXPECT_EQ(Text(Slurp(d / "h5/summary.json"), "telemetry_sha256"),
            Text(Slurp(d / "csv/summary.json"), "telemetry_sha256"));
  Spit(d / "check.py",
       "import sys, h5py\n"
       "f = h5py.File(sys.argv[1], 'r')\n"
       "print('datasets', sorted(f.keys()))\n"
       "for name in ('robot1', 'robot2'):\n"
       "    ds = f[name]\n"
       "    lines = open(sys.argv[2] + '/' + name + '.csv').read().splitlines()\n"
       "    header = lines[0].split(',')\n"
       "    assert list(ds.dtype.names) == header, (ds.dtype.names, header)\n"
       "    assert ds.chunks == (1024,) and ds.maxshape == (None,), (ds.chunks, ds.maxshape)\n"
       "    assert ds.shape == (len(lines) - 1,), (ds.shape, len(lines))\n"
       "    rows = ds[:]\n"
       "    bad = 0\n"
       "    for r, line in enumerate(lines[1:]):\n"
       "        for c, cell in enumerate(line.split(',')):\n"
       "            v = rows[r][c]\n"
       "            if (int(cell) != v) if ds.dtype[c].kind == 'i' else (float(cell) != v): bad += 1\n"
       "    print(name, ds.shape[0], 'rows', len(header), 'columns', bad, 'differ')\n");
  const int rc = std::system(("/usr/bin/python3 " + (d / "check.py").string() + " " +
                              (d / "h5/telemetry/telemetry.h5").string() + " " +
                              (d / "csv/telemetry").string() + " > " + (d / "py.log").string() + " 2>&1")
                                 .c_str());
  Ran py;
  py.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  py.log = Slurp(d / "py.log");
  EXPECT_EQ(py.code, 0) << py.log;
  EXPECT_EQ(
      py.log,
      "datasets ['robot1', 'robot2']\nrobot1 1501 rows 87 columns 0 differ\nrobot2 1500 rows 87 columns 0 "
      "differ\n");
}

// SIGINT of an HDF5 run: the file is closed whole, every robot's dataset holding a row per 100 ms up
// to where the run stopped.
TEST(RunDir, SigintLeavesAWholeHdf5File) {
  const fs::path d = FreshDir("rundir_test", "hdf5_sigint");
  const fs::path out = d / "run";
  fs::create_directories(d);
  const pid_t pid = Start({"run", kFct, "--telemetry-format", "hdf5", "--out", out.string()}, d / "log");
  ASSERT_TRUE(WaitForBytes(pid, out / "telemetry/telemetry.h5", 3'000'000)) << Slurp(d / "log");
  ::kill(pid, SIGINT);
  ASSERT_EQ(Reap(pid), 130) << Slurp(d / "log");
  const std::string summary = Slurp(out / "summary.json");
  EXPECT_EQ(Text(summary, "ended"), "interrupted") << summary;
  const auto at_ms = static_cast<long long>(std::llround(Number(summary, "duration_s") * 1000));
  Spit(d / "rows.py",
       "import sys, h5py\n"
       "f = h5py.File(sys.argv[1], 'r')\n"
       "print(' '.join('%s %d' % (k, f[k].shape[0]) for k in sorted(f.keys())))\n");
  const int rc =
      std::system(("/usr/bin/python3 " + (d / "rows.py").string() + " " +
                   (out / "telemetry/telemetry.h5").string() + " > " + (d / "py.log").string() + " 2>&1")
                      .c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << Slurp(d / "py.log");
  const std::string n = std::to_string((at_ms + 99) / 100);
  EXPECT_EQ(Slurp(d / "py.log"), "robot1 " + n + " robot2 " + n + " robot3 " + n + "\n");
}

}  // namespace
