#include "fast/run/processes.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "fast/hydra/net.h"
#include "fast/hydra/pps.h"
#include "fast/hydra/server.h"
#include "fast/run/checkpointing.h"
#include "fast/run/live_feed.h"
#include "fast/run/simulation.h"
#include "fast/scenario/wiring.h"
#include "fast/spacecraft/hydra_peers.h"
#include "fast/telemetry/telemetry.h"

extern char** environ;

namespace fast::run {

namespace fs = std::filesystem;
using telemetry::JsonNumber;
using telemetry::JsonString;

namespace {

constexpr int kPartFormat = 3;

// [A-Za-z0-9_-] (and '.' if `dot`), other characters as '_', at most 64.
std::string Sanitize(const std::string& s, bool dot) {
  std::string out;
  for (char c : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || (dot && c == '.');
    out += ok ? c : '_';
  }
  if (out.empty()) out = "run";
  return out.substr(0, 64);
}

core::Status Ensure(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return core::Error{fmt::format("{}: cannot create: {}", dir.string(), ec.message())};
  return {};
}

// Writes through a temporary file and a rename, so processes sharing a directory never see (or
// leave) half a file.
core::Status WriteAtomically(const fs::path& path, std::string_view text) {
  const fs::path tmp = path.string() + fmt::format(".tmp{}", ::getpid());
  auto w = telemetry::WriteFile(tmp, text);
  if (!w.ok()) return w;
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec)
    return core::Error{fmt::format("{}: cannot rename to {}: {}", tmp.string(), path.string(), ec.message())};
  return {};
}

// ---- part files ----

std::string PartJson(const scenario::FormationSpec& spec, const ProcessPart& pp, const std::string& digest) {
  const SpacecraftPart& p = pp.spacecraft.at(0);
  const SpacecraftSummary& s = p.summary;
  std::string starts, events;
  for (const auto& [m, t] : p.manoeuvre_starts)
    starts += fmt::format("{}[{}, {}]", starts.empty() ? "" : ", ", m, JsonNumber(t));
  auto event = [](const telemetry::Event& e) {
    return fmt::format("    {{\"true_ns\": {}, \"spacecraft\": {}, \"kind\": {}, \"detail\": {}}}", e.true_ns,
                       JsonString(e.spacecraft), JsonString(e.kind), JsonString(e.detail_json));
  };
  std::string sc_events, lost_events;
  for (const auto& e : p.events) sc_events += (sc_events.empty() ? "\n" : ",\n") + event(e);
  for (const auto& e : pp.events) lost_events += (lost_events.empty() ? "\n" : ",\n") + event(e);
  return fmt::format(
      "{{\n  \"format\": {},\n  \"scenario\": {},\n  \"seed\": {},\n  \"duration_s\": {},\n"
      "  \"process\": {{\"mode\": {}, \"wall_s\": {}, \"overruns\": {}, \"lateness_p99_us\": {}, "
      "\"windows\": {}, \"window_ms\": {}, \"step_ms\": {}, \"schedule\": {}, \"isc_routed\": {}, "
      "\"isc_dropped\": {}}},\n"
      "  \"spacecraft\": {{\"index\": {}, \"name\": {}, \"propellant_used_kg\": {}, \"overruns\": {}, "
      "\"fsw\": {}, \"fsw_missed_interrupts\": {}, \"ticks\": {}, \"interrupts\": {}, \"messages_sent\": {}, "
      "\"messages_delivered\": {}, \"max_radius_m\": {}, \"reached_wall\": {}, "
      "\"max_offset_estimate_error_s\": {}, \"offset_estimates\": {}, \"manoeuvre_starts\": [{}], "
      "\"relative\": {}, \"realtime\": {}}},\n"
      "  \"events\": [{}{}],\n  \"peers_lost\": [{}{}],\n"
      "  \"telemetry\": {},\n  \"telemetry_rows\": {},\n  \"telemetry_sha256\": {},\n  \"samples\": {}\n}}\n",
      kPartFormat, JsonString(spec.name), spec.seed, JsonNumber(spec.duration_s), JsonString(pp.mode),
      JsonNumber(pp.wall_s), pp.overruns, JsonNumber(pp.lateness_p99_us), pp.windows,
      JsonNumber(pp.window_ms), JsonNumber(pp.step_ms), JsonString(pp.schedule), pp.isc_routed,
      pp.isc_dropped, p.index, JsonString(s.name), JsonNumber(s.propellant_used_kg), s.overruns,
      s.fsw ? "true" : "false", s.fsw_missed_interrupts, s.ticks, s.interrupts, s.messages_sent,
      s.messages_delivered, JsonNumber(s.max_radius_m), s.reached_wall ? "true" : "false",
      JsonNumber(p.max_offset_estimate_error_s), p.offset_estimates, starts, RelativeJson(s),
      RealtimeJson(s.realtime), sc_events, sc_events.empty() ? "" : "\n  ", lost_events,
      lost_events.empty() ? "" : "\n  ", JsonString("telemetry/" + s.name + ".csv"),
      p.integrator_error_ns.size(), JsonString(digest), JsonString("parts/" + s.name + ".samples.csv"));
}

std::string SamplesCsv(const Track& t) {
  std::string out = "true_ns,x_m,y_m,z_m\n";
  for (std::size_t r = 0; r < t.p.size(); ++r)
    out += fmt::format("{},{},{},{}\n", t.true_ns[r], t.p[r].x(), t.p[r].y(), t.p[r].z());
  return out;
}

std::optional<double> ToDouble(std::string_view s) {
  if (s == "null") return std::numeric_limits<double>::quiet_NaN();
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}
std::optional<std::int64_t> ToInt(std::string_view s) {
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

// Reads one part file; errors name the file and the key.
class PartReader {
 public:
  explicit PartReader(std::string file) : file_(std::move(file)) {}
  const std::string& error() const { return error_; }
  YAML::Node Get(const YAML::Node& n, const char* key) {
    if (!error_.empty()) return {};
    YAML::Node v = n[key];
    if (!v) error_ = fmt::format("{}: no key '{}'", file_, key);
    return v;
  }
  std::string Str(const YAML::Node& n, const char* key) {
    auto v = Get(n, key);
    return v && v.IsScalar() ? v.Scalar() : Fail<std::string>(key, "a string");
  }
  double Num(const YAML::Node& n, const char* key) {
    auto v = Get(n, key);
    if (v && v.IsNull()) return std::numeric_limits<double>::quiet_NaN();
    auto d = v && v.IsScalar() ? ToDouble(v.Scalar()) : std::nullopt;
    return d ? *d : Fail<double>(key, "a number");
  }
  std::int64_t Int(const YAML::Node& n, const char* key) {
    auto v = Get(n, key);
    auto d = v && v.IsScalar() ? ToInt(v.Scalar()) : std::nullopt;
    return d ? *d : Fail<std::int64_t>(key, "an integer");
  }
  bool Bool(const YAML::Node& n, const char* key) {
    const std::string s = Str(n, key);
    if (s == "true") return true;
    if (s != "false" && error_.empty())
      error_ = fmt::format("{}: key '{}': expected true or false", file_, key);
    return false;
  }
  template <typename T>
  T Fail(const char* key, const char* what) {
    if (error_.empty()) error_ = fmt::format("{}: key '{}': expected {}", file_, key, what);
    return T{};
  }

 private:
  std::string file_, error_;
};

core::Result<ProcessPart> ReadPart(const fs::path& dir, const scenario::FormationSpec& spec, int index) {
  const std::string name = spec.spacecraft[static_cast<std::size_t>(index)].name;
  const fs::path file = dir / "parts" / (name + ".json");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const std::exception& e) {
    return core::Error{fmt::format("{}: {}", file.string(), e.what())};
  }
  PartReader r(file.string());
  ProcessPart pp;
  const std::int64_t format = r.Int(root, "format");
  if (r.error().empty() && format != kPartFormat)
    return core::Error{
        fmt::format("{}: part format {}, this build reads {}", file.string(), format, kPartFormat)};
  const std::string scenario = r.Str(root, "scenario");
  const std::int64_t seed = r.Int(root, "seed");
  const double duration = r.Num(root, "duration_s");
  if (r.error().empty() &&
      (scenario != spec.name || static_cast<std::uint64_t>(seed) != spec.seed || duration != spec.duration_s))
    return core::Error{
        fmt::format("{}: a part of scenario '{}' seed {} for {} s, but the run is '{}' seed {} for {} s",
                    file.string(), scenario, seed, duration, spec.name, spec.seed, spec.duration_s)};
  const YAML::Node proc = r.Get(root, "process");
  pp.mode = r.Str(proc, "mode");
  pp.wall_s = r.Num(proc, "wall_s");
  pp.overruns = r.Int(proc, "overruns");
  pp.lateness_p99_us = r.Num(proc, "lateness_p99_us");
  pp.windows = r.Int(proc, "windows");
  pp.window_ms = r.Num(proc, "window_ms");
  pp.step_ms = r.Num(proc, "step_ms");
  pp.schedule = r.Str(proc, "schedule");
  pp.isc_routed = r.Int(proc, "isc_routed");
  pp.isc_dropped = r.Int(proc, "isc_dropped");
  const YAML::Node sc = r.Get(root, "spacecraft");
  SpacecraftPart p;
  p.index = static_cast<int>(r.Int(sc, "index"));
  SpacecraftSummary& s = p.summary;
  s.name = r.Str(sc, "name");
  if (r.error().empty() && (p.index != index || s.name != name))
    return core::Error{fmt::format("{}: holds spacecraft {} '{}', expected {} '{}'", file.string(), p.index,
                                   s.name, index, name)};
  s.propellant_used_kg = r.Num(sc, "propellant_used_kg");
  s.overruns = r.Int(sc, "overruns");
  s.fsw = r.Bool(sc, "fsw");
  s.fsw_missed_interrupts = r.Int(sc, "fsw_missed_interrupts");
  s.ticks = r.Int(sc, "ticks");
  s.interrupts = r.Int(sc, "interrupts");
  s.messages_sent = r.Int(sc, "messages_sent");
  s.messages_delivered = r.Int(sc, "messages_delivered");
  s.max_radius_m = r.Num(sc, "max_radius_m");
  s.reached_wall = r.Bool(sc, "reached_wall");
  p.max_offset_estimate_error_s = r.Num(sc, "max_offset_estimate_error_s");
  p.offset_estimates = r.Int(sc, "offset_estimates");
  if (const YAML::Node rel = r.Get(sc, "relative"); r.error().empty() && !rel.IsNull()) {
    s.relative_queries = r.Int(rel, "queries");
    s.relative_lost = r.Int(rel, "lost");
    s.relative_age_mean_ms = r.Num(rel, "age_mean_ms");
    s.relative_age_max_ms = r.Num(rel, "age_max_ms");
  }
  if (const YAML::Node rt = r.Get(sc, "realtime"); r.error().empty() && !rt.IsNull()) {
    RealtimeFigures& f = s.realtime;
    f.present = true;
    f.wakes = r.Int(rt, "wakes");
    f.lateness_p50_us = r.Num(rt, "lateness_p50_us");
    f.lateness_p99_us = r.Num(rt, "lateness_p99_us");
    f.lateness_max_us = r.Num(rt, "lateness_max_us");
    if (const YAML::Node pps = r.Get(rt, "pps"); r.error().empty() && !pps.IsNull()) {
      f.pps = true;
      f.pps_received = r.Int(pps, "received");
      f.pps_lost = r.Int(pps, "lost");
      f.pps_latency_p50_us = r.Num(pps, "latency_p50_us");
      f.pps_latency_p99_us = r.Num(pps, "latency_p99_us");
      f.pps_latency_max_us = r.Num(pps, "latency_max_us");
      f.pps_jitter_p99_us = r.Num(pps, "jitter_p99_us");
      f.pps_integrator_error_p99_us = r.Num(pps, "integrator_error_p99_us");
      f.pps_integrator_error_max_us = r.Num(pps, "integrator_error_max_us");
    }
    if (const YAML::Node isc = r.Get(rt, "isc"); r.error().empty() && !isc.IsNull()) {
      auto num = [&](const char* k) {
        const double v = r.Num(isc, k);
        return std::isnan(v) ? -1.0 : v;
      };
      f.isc_received = r.Int(isc, "received");
      f.isc_latency_p50_us = num("latency_p50_us");
      f.isc_latency_p99_us = num("latency_p99_us");
      f.isc_latency_max_us = num("latency_max_us");
    }
    if (const YAML::Node c = r.Get(rt, "clock"); r.error().empty() && !c.IsNull()) {
      f.host_clock = true;
      f.host_timebase = r.Str(c, "timebase");
      const YAML::Node ntp = r.Get(c, "ntp");
      f.ntp_read = r.Bool(ntp, "read");
      f.ntp_synchronised = r.Bool(ntp, "synchronised");
      f.ntp_frequency_ppm = r.Num(ntp, "frequency_ppm");
      f.ntp_estimated_error_us = r.Num(ntp, "estimated_error_us");
      f.ntp_compensation_ppm = r.Num(c, "compensation_ppm");
    }
  }
  const YAML::Node starts = r.Get(sc, "manoeuvre_starts");
  if (r.error().empty())
    for (const auto& item : starts) {
      const bool pair = item.IsSequence() && item.size() == 2;
      const std::int64_t m = pair ? ToInt(item[0].Scalar()).value_or(-1) : -1;
      const double t = pair ? ToDouble(item[1].Scalar()).value_or(-1.0) : -1.0;
      if (m < 0 || t < 0)
        return core::Error{
            fmt::format("{}: key 'manoeuvre_starts': expected [number, seconds] pairs", file.string())};
      p.manoeuvre_starts.emplace_back(m, t);
    }
  auto events = [&](const char* key, std::vector<telemetry::Event>& out) {
    const YAML::Node list = r.Get(root, key);
    if (!r.error().empty()) return;
    for (const auto& e : list)
      out.push_back({r.Int(e, "true_ns"), r.Str(e, "spacecraft"), r.Str(e, "kind"), r.Str(e, "detail")});
  };
  events("events", p.events);
  events("peers_lost", pp.events);
  if (!r.error().empty()) return core::Error{r.error()};

  // Its formation samples.
  const fs::path samples = dir / "parts" / (name + ".samples.csv");
  std::ifstream in(samples);
  if (!in) return core::Error{fmt::format("{}: cannot open: {}", samples.string(), std::strerror(errno))};
  std::string line;
  std::getline(in, line);
  for (int row = 2; std::getline(in, line); ++row) {
    std::array<std::string_view, 4> f;
    std::size_t k = 0, from = 0;
    for (std::size_t c = 0; c <= line.size() && k < 4; ++c)
      if (c == line.size() || line[c] == ',') {
        f[k++] = std::string_view(line).substr(from, c - from);
        from = c + 1;
      }
    auto t = ToInt(f[0]);
    auto x = ToDouble(f[1]), y = ToDouble(f[2]), z = ToDouble(f[3]);
    if (k != 4 || !t || !x || !y || !z)
      return core::Error{fmt::format("{}:{}: expected true_ns,x_m,y_m,z_m", samples.string(), row)};
    p.track.true_ns.push_back(*t);
    p.track.p.push_back(math::Vec3(*x, *y, *z));
  }
  pp.spacecraft.push_back(std::move(p));
  return pp;
}

// Feeds a telemetry CSV to the digest as FormatCsv does (every line without its wall-clock field)
// and takes integ_ns - true_ns of every row.
core::Status DigestCsv(const fs::path& path, telemetry::Sha256& digest,
                       std::vector<std::int64_t>& integ_err) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::Error{fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))};
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t wall = SIZE_MAX, true_col = SIZE_MAX, integ_col = SIZE_MAX;
  std::string out;
  out.reserve(std::min<std::size_t>(text.size(), 1 << 22));
  std::size_t pos = 0;
  for (int row = 1; pos < text.size(); ++row) {
    const std::size_t eol = text.find('\n', pos);
    if (eol == std::string::npos)
      return core::Error{fmt::format("{}:{}: the last line has no end", path.string(), row)};
    const std::string_view line(text.data() + pos, eol - pos);
    std::size_t field = 0, from = 0;
    std::int64_t t_true = 0, t_integ = 0;
    bool first = true;
    for (std::size_t c = 0; c <= line.size(); ++c) {
      if (c < line.size() && line[c] != ',') continue;
      const std::string_view cell = line.substr(from, c - from);
      if (row == 1) {
        if (cell == telemetry::kWallColumn) wall = field;
        if (cell == "true_ns") true_col = field;
        if (cell == "integ_ns") integ_col = field;
      } else if (field == true_col || field == integ_col) {
        auto v = ToInt(cell);
        if (!v) return core::Error{fmt::format("{}:{}: expected an integer time", path.string(), row)};
        (field == true_col ? t_true : t_integ) = *v;
      }
      if (field != wall) {
        if (!first) out += ',';
        out += cell;
        first = false;
      }
      ++field;
      from = c + 1;
    }
    out += '\n';
    if (row == 1 && (true_col == SIZE_MAX || integ_col == SIZE_MAX))
      return core::Error{fmt::format("{}:1: no true_ns and integ_ns columns", path.string())};
    if (row > 1) integ_err.push_back(t_integ - t_true);
    if (out.size() >= (1u << 22)) {
      digest.Update(out);
      out.clear();
    }
    pos = eol + 1;
  }
  digest.Update(out);
  return {};
}

// ---- child processes ----

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return fmt::format("killed by signal {} ({})", WTERMSIG(status), strsignal(WTERMSIG(status)));
  return "ended";
}

struct Child {
  std::string name;
  pid_t pid = -1;
  int fd = -1;  // its stdout
  std::string buf;
  bool exited = false;
  int status = 0;
  // The last progress line.
  double sim_s = 0;
  std::int64_t samples = 0, sample_true_ns = 0;
  math::Vec3 p = math::Vec3::Zero();
};

// Kills (SIGKILL) and reaps whatever of the children still runs: on every way out.
class Children {
 public:
  ~Children() {
    for (auto& c : list) {
      if (c.fd >= 0) ::close(c.fd);
      if (c.pid > 0 && !c.exited) {
        ::kill(c.pid, SIGKILL);
        ::waitpid(c.pid, &c.status, 0);
      }
    }
  }
  std::vector<Child> list;
};

core::Result<pid_t> Spawn(const std::vector<std::string>& args, const std::vector<std::string>& env,
                          int* out_fd) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return core::Error{fmt::format("pipe: {}", std::strerror(errno))};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // Its own process group (the terminal's Ctrl-C reaches us only; we forward it), default signal
  // dispositions and an empty mask whatever ours are.
  sigset_t none, dflt;
  sigemptyset(&none);
  sigemptyset(&dflt);
  sigaddset(&dflt, SIGINT);
  sigaddset(&dflt, SIGTERM);
  sigaddset(&dflt, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &dflt);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::vector<char*> argv, envp;
  std::vector<std::string> a = args, e = env;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  for (auto& s : e) envp.push_back(s.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    return core::Error{fmt::format("cannot start {}: {}", args[0], std::strerror(rc))};
  }
  *out_fd = fds[0];
  return pid;
}

// As a subreaper (`fast run --processes` is one), processes orphaned to us (flight software of a
// killed spacecraft process that outlived it): killed and reaped. Called once our own children are
// reaped, so any child left is such an orphan.
void KillStrays() {
  int subreaper = 0;
  if (::prctl(PR_GET_CHILD_SUBREAPER, &subreaper) != 0 || !subreaper) return;
  const pid_t self = ::getpid();
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string pid_s = e.path().filename().string();
    if (pid_s.empty() || !std::all_of(pid_s.begin(), pid_s.end(), ::isdigit)) continue;
    std::ifstream f(e.path() / "stat");
    std::string stat;
    std::getline(f, stat);
    const auto close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 1));
    std::string state;
    long ppid = 0;
    rest >> state >> ppid;
    if (ppid != self) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(pid_s));
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
}

// Shared-memory objects of the run left by a killed process: reflective-memory blocks
// (/fast.<run>.*) and HYDRA rings of our server (/fast-hydra-<pid>-*).
int RemoveShm(const std::string& run, pid_t server_pid) {
  int removed = 0;
  std::error_code ec;
  const std::string a = "fast." + run + ".", b = fmt::format("fast-hydra-{}-", server_pid);
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(a, 0) == 0 || n.rfind(b, 0) == 0) {
      std::error_code rm;
      if (fs::remove(e.path(), rm)) ++removed;
    }
  }
  return removed;
}

}  // namespace

bool FollowSupervisor(int sig) {
  const char* v = std::getenv(kSupervisorEnv);
  if (v == nullptr || *v == '\0') return true;
  const long want = std::strtol(v, nullptr, 10);
  if (want <= 0) return true;
  if (::getppid() != want) return false;  // started by it but it is gone (or not ours: leave too)
  ::prctl(PR_SET_PDEATHSIG, sig);
  return ::getppid() == want;  // it may have died just before the prctl
}

// ---- one spacecraft ----

core::Result<RunSummary> RunSpacecraft(const scenario::FormationSpec& in, const RunOptions& o,
                                       const SpacecraftProcessOptions& p, const Checkpoint* from) {
  const scenario::FormationSpec spec = from ? in : Resolve(in, o);
  const bool realtime = spec.timing.mode == scenario::TimingSpec::Mode::kRealtime;
  if (realtime && (from || o.checkpoint_every_s > 0))
    return core::Error{"checkpoints are taken and resumed in lockstep only: use --mode lockstep"};
  int index = -1;
  std::string names;
  for (std::size_t i = 0; i < spec.spacecraft.size(); ++i) {
    if (spec.spacecraft[i].name == p.name) index = static_cast<int>(i);
    names += (i ? ", " : "") + spec.spacecraft[i].name;
  }
  if (index < 0)
    return core::Error{fmt::format("{}: no spacecraft '{}' (it has {})", spec.file, p.name, names)};
  const std::string run = p.run.empty() ? Sanitize(spec.name, true) : p.run;
  if (Sanitize(run, true) != run)
    return core::Error{fmt::format("run name '{}' must be 1 to 64 characters of [A-Za-z0-9_.-]", run)};

  spacecraft::HydraPeerOptions ho;
  ho.server = p.server;
  ho.run = run;
  ho.process = index;
  ho.processes = static_cast<int>(spec.spacecraft.size());
  ho.host_id = p.host_id;
  ho.connect_timeout_ns = p.connect_timeout_ns;
  // A killed peer is seen at once (its connection closes) and a hung one after peer_timeout_ns; the
  // lease only has to outlast a loaded machine's scheduling gaps: at 200 ms the heartbeat of a
  // spacecraft process under a sanitizer on two busy cores was missed and a live peer dropped.
  ho.lease_ns = 2'000'000'000;
  if (realtime) {
    // Real time: a packet per message and per node-state publication, not one per window; the
    // receive threads take them off at once, so a deep queue of small packets.
    ho.max_payload = 16 * 1024;
    ho.depth = 256;
  }
  auto link = spacecraft::ConnectHydraPeers(ho);
  if (!link.ok()) return link.error();
  std::printf("spacecraft '%s': %s\n", p.name.c_str(), (*link)->Describe().c_str());
  std::fflush(stdout);

  SimulationOptions so;
  so.local = {index};
  so.link = std::move(*link);
  so.threads = 1;
  so.peer_timeout_ns = p.peer_timeout_ns;
  so.fsw.run_id = Sanitize(run, false);
  so.fsw.interfaces_dir = o.interfaces_dir;
  so.fsw.process_host = o.fsw_process_host;
  so.fsw.force_processes = o.fsw_processes;
  if (from) so.fsw.restore_images = &from->fsw_images;
  if (p.abort_at_tick >= 0) {
    const std::int64_t at = p.abort_at_tick;
    so.on_built = [index, at](spacecraft::Formation& f) {
      f.at(index).On(spacecraft::Phase::kSensorsWritten, [at](spacecraft::TickContext& c) {
        if (c.tick != at) return;
        std::fprintf(stderr, "spacecraft '%s': aborting at tick %lld (test hook)\n", c.sc.name().c_str(),
                     static_cast<long long>(at));
        std::fflush(nullptr);
        ::raise(SIGKILL);
      });
    };
  }
  // Real time: the head node's pulses (hydra/pps.h) fix true time 0 (pulse 0's epoch, on this
  // host's clock) and, with local timing, discipline the spacecraft's integrator time. The listener
  // joins once this process is built and started, so the head node picks the epoch when every
  // spacecraft process is ready to run.
  std::unique_ptr<hydra::Client> pps_client;
  std::unique_ptr<hydra::PpsListener> pps;
  struct Origin {
    std::mutex mu;
    std::condition_variable cv;
    std::int64_t mono_ns = 0;  // CLOCK_MONOTONIC of true time 0, once pulse 0 is in
    spacecraft::Spacecraft* sc = nullptr;
  };
  auto origin = std::make_shared<Origin>();
  if (realtime) {
    so.external_pps = true;
    const std::int64_t wait_ns = p.connect_timeout_ns;
    so.realtime_origin = [origin, wait_ns]() -> std::int64_t {
      std::unique_lock lock(origin->mu);
      origin->cv.wait_for(lock, std::chrono::nanoseconds(wait_ns), [&] { return origin->mono_ns != 0; });
      return origin->mono_ns;
    };
  }
  auto sim = Simulation::Build(spec, std::move(so));
  if (!sim.ok()) return sim.error();
  Simulation* s = sim->get();
  if (realtime) {
    {
      std::lock_guard lock(origin->mu);
      origin->sc = &s->formation().at(index);
    }
    hydra::ClientOptions co;
    co.name = fmt::format("{}-{}.pps", run, index);
    co.server = p.server;
    co.host_id = p.host_id;
    co.lease_ns = 2'000'000'000;
    co.connect_timeout_ns = p.connect_timeout_ns;
    auto c = hydra::Client::Connect(co);
    if (!c.ok()) return core::Error{"PPS: " + c.error().message};
    pps_client = std::move(*c);
    hydra::PpsListenerOptions lo;
    lo.service = run + ".pps";
    lo.period_ns = core::SimTime::FromSeconds(spec.timing.pps_period_s).ns;
    lo.fifo = o.realtime_fifo;
    auto l = hydra::PpsListener::Start(*pps_client, lo, [origin](const hydra::PpsArrival& a) {
      std::unique_lock lock(origin->mu);
      if (origin->mono_ns == 0) {
        // The first pulse names the epoch: true time 0 on this host's clock.
        origin->mono_ns = a.pulse.epoch_realtime_ns - (hydra::WallNs() - hydra::MonotonicNs());
        origin->cv.notify_all();
      }
      if (a.pulse.count >= 1 && origin->sc != nullptr)
        origin->sc->PulseArrived(static_cast<std::int64_t>(a.pulse.count),
                                 core::SimTime{a.arrival_mono_ns - origin->mono_ns});
    });
    if (!l.ok()) return core::Error{"PPS: " + l.error().message};
    pps = std::move(*l);
  }
  if (from) {
    auto r = Restore(*s, *from, p.name);
    if (!r.ok()) return r.error();
  }
  std::unique_ptr<Checkpointing> checkpointing;
  std::function<core::Status(core::SimTime)> checkpoint;
  if (o.checkpoint_every_s > 0) {
    auto c = Checkpointing::Start(*s, spec, o.out_dir / "checkpoints", p.name, from);
    if (!c.ok()) return c.error();
    checkpointing = std::move(*c);
    checkpoint = checkpointing->Function();
  }
  std::function<void(const Progress&)> progress;
  if (p.progress_lines)
    progress = [s, index](const Progress& pr) {
      const Track& t = s->track(index);
      const std::size_t k = t.p.size();
      std::printf("progress %s %zu %lld %s %s %s\n", fmt::format("{}", pr.sim_s).c_str(), k,
                  static_cast<long long>(k ? t.true_ns[k - 1] : 0),
                  fmt::format("{}", k ? t.p[k - 1].x() : 0.0).c_str(),
                  fmt::format("{}", k ? t.p[k - 1].y() : 0.0).c_str(),
                  fmt::format("{}", k ? t.p[k - 1].z() : 0.0).c_str());
      std::fflush(stdout);
    };
  // `fast run --processes --view`: this spacecraft's rows and ISC records, published as they come.
  std::unique_ptr<ViewFeedPublisher> feed;
  if (p.view_feed) {
    auto v = ViewFeedPublisher::Start(
        p.server, run, index, RowTap::Attach(s->formation()),
        [s](std::size_t k, std::vector<IscRecord>* out) { s->IscSince(k, out); }, p.host_id);
    if (!v.ok()) return v.error();
    feed = std::move(*v);
  }
  std::function<bool()> stop;
  if (o.stop) stop = [flag = o.stop] { return flag->load(); };
  auto ran = s->Run(progress, o.progress_period_s, stop, {}, 0.05, checkpoint,
                    core::SimTime::FromSeconds(o.checkpoint_every_s));
  feed.reset();  // its last rows sent
  if (pps) {
    pps->Stop();
    std::lock_guard lock(origin->mu);
    origin->sc = nullptr;
    s->SetPpsStats(pps->stats(), pps->setup_message());
  }
  if (checkpointing) {
    auto f = checkpointing->Finish();
    if (ran.ok() && !f.ok()) return f.error();
  }
  if (!ran.ok()) return ran.error();

  const ProcessPart part = s->Collect();
  telemetry::Sha256 digest;
  auto w = s->WriteTelemetry(o.out_dir, &digest);
  if (!w.ok()) return w.error();
  auto wi = s->WriteIsc(o.out_dir);
  if (!wi.ok()) return wi.error();
  const std::string hex = digest.HexDigest();
  for (auto st : {Ensure(o.out_dir / "parts"),
                  WriteAtomically(o.out_dir / "parts" / (p.name + ".samples.csv"),
                                  SamplesCsv(part.spacecraft[0].track)),
                  WriteAtomically(o.out_dir / "parts" / (p.name + ".json"), PartJson(spec, part, hex)),
                  WriteAtomically(o.out_dir / "scenario.resolved.yaml", scenario::WriteResolved(spec))})
    if (!st.ok()) return st.error();

  RunSummary sum;
  sum.scenario = spec.name;
  sum.seed = spec.seed;
  sum.mode = part.mode;
  sum.timing = spacecraft::TimingName(scenario::ToSpacecraftTiming(spec.timing.timing));
  sum.duration_s = spec.duration_s;
  sum.wall_s = part.wall_s;
  sum.realtime_factor = part.wall_s > 0 ? spec.duration_s / part.wall_s : 0;
  sum.windows = part.windows;
  sum.spacecraft = {part.spacecraft[0].summary};
  sum.telemetry_sha256 = hex;
  return sum;
}

// ---- merge ----

core::Result<RunSummary> MergeRun(const fs::path& dir, const scenario::FormationSpec* given) {
  scenario::FormationSpec loaded;
  if (!given) {
    auto s = scenario::LoadScenario((dir / "scenario.resolved.yaml").string());
    if (!s.ok()) return s.error();
    loaded = std::move(*s);
  }
  const scenario::FormationSpec& spec = given ? *given : loaded;
  std::vector<ProcessPart> processes;
  telemetry::Sha256 digest;
  std::error_code ec;
  for (std::size_t i = 0; i < spec.spacecraft.size(); ++i) {
    const std::string& name = spec.spacecraft[i].name;
    if (!fs::exists(dir / "parts" / (name + ".json"), ec)) continue;  // lost
    auto pp = ReadPart(dir, spec, static_cast<int>(i));
    if (!pp.ok()) return pp.error();
    auto d = DigestCsv(dir / "telemetry" / (name + ".csv"), digest, pp->spacecraft[0].integrator_error_ns);
    if (!d.ok()) return d.error();
    processes.push_back(std::move(*pp));
  }
  if (processes.empty())
    return core::Error{
        fmt::format("{}: no spacecraft parts (parts/<spacecraft>.json) to merge", dir.string())};
  telemetry::EventLog events;
  RunSummary sum = Summarize(spec, processes, &events);
  sum.telemetry_sha256 = digest.HexDigest();
  auto w = WriteRunFiles(dir, spec, sum, events);
  if (!w.ok()) return w.error();
  return sum;
}

// ---- every spacecraft as a process ----

core::Result<scenario::FormationSpec> OpenSplitCheckpoint(const fs::path& dir,
                                                          const scenario::FormationSpec* expect) {
  if (!fs::is_directory(dir))
    return RefusedCheckpoint(
        fmt::format("{}: not the checkpoint of a split run (a directory of NAME.ckpt files)", dir.string()));
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".ckpt") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty())
    return RefusedCheckpoint(fmt::format("{}: no checkpoint files (NAME.ckpt)", dir.string()));
  auto first = OpenCheckpoint(files.front(), expect);
  if (!first.ok()) return first.error();
  for (const auto& s : first->spec.spacecraft) {
    const fs::path f = dir / (s.name + ".ckpt");
    if (!fs::exists(f))
      return RefusedCheckpoint(fmt::format("{}: incomplete: no {} (the process of '{}' did not write it)",
                                           dir.string(), f.filename().string(), s.name));
    auto c = OpenCheckpoint(f, &first->spec);
    if (!c.ok()) return c.error();
    if (c->process != s.name)
      return RefusedCheckpoint(
          fmt::format("{}: written by the process of '{}'", f.string(),
                      c->process.empty() ? std::string("every spacecraft") : c->process));
    if (c->checkpoint.header.time != first->checkpoint.header.time)
      return RefusedCheckpoint(
          fmt::format("{}: taken at another time than {}", f.string(), files.front().string()));
  }
  return std::move(first->spec);
}

core::Result<RunSummary> RunProcesses(const scenario::FormationSpec& in, const RunOptions& o,
                                      const ProcessesOptions& p) {
  const scenario::FormationSpec spec = p.resume.empty() ? Resolve(in, o) : in;
  const bool realtime = spec.timing.mode == scenario::TimingSpec::Mode::kRealtime;
  if (realtime && (!p.resume.empty() || o.checkpoint_every_s > 0))
    return core::Error{"checkpoints are taken and resumed in lockstep only: use --mode lockstep"};
  if (!(std::abs(spec.duration_s) <= scenario::kMaxTimeSeconds))
    return core::Error{
        fmt::format("duration {} s: at most {:g} s (simulated time counts nanoseconds in 64 bits)",
                    spec.duration_s, scenario::kMaxTimeSeconds)};
  const core::SimTime duration = core::SimTime::FromSeconds(spec.duration_s);
  if (duration.ns <= 0 || duration.ns % core::kTick.ns != 0)
    return core::Error{fmt::format("duration {} s must be a positive whole number of ms", spec.duration_s)};
  if (p.executable.empty()) return core::Error{"--processes needs the fast executable"};
  // A clean directory: no part or telemetry of an earlier run may pass for this one's. Only a FAST
  // run directory is cleaned (PrepareRunDir); a resumed run keeps its checkpoints.
  RunDirPolicy clean;
  clean.overwrite = true;
  clean.keep_checkpoints = !p.resume.empty();
  if (auto s = PrepareRunDir(o.out_dir, clean); !s.ok()) return s.error();
  if (auto s = Ensure(o.out_dir / "telemetry"); !s.ok()) return s.error();
  if (auto s = Ensure(o.out_dir / "logs"); !s.ok()) return s.error();
  std::error_code ec;
  // Every process runs the scenario as resolved here (overrides applied, defaults filled in,
  // vehicle files by absolute path), not the file it came from with the options again.
  const fs::path resolved = fs::absolute(o.out_dir / "scenario.resolved.yaml");
  if (p.resume.empty())
    if (auto s = WriteAtomically(resolved, scenario::WriteResolved(spec)); !s.ok()) return s.error();

  hydra::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;
  auto server = hydra::Server::Start(so);
  if (!server.ok()) return core::Error{"HYDRA server: " + server.error().message};
  const std::string run = fmt::format("p{}", ::getpid());
  // Real time: this process is the head node; its PPS thread starts the pulses once every spacecraft
  // process listens (pulse 0 is true time 0 for all of them).
  std::unique_ptr<hydra::Client> head;
  std::unique_ptr<hydra::PpsSource> pps;
  if (realtime) {
    hydra::ClientOptions co;
    co.name = run + ".head";
    co.server = (*server)->address();
    co.lease_ns = 2'000'000'000;
    auto c = hydra::Client::Connect(co);
    if (!c.ok()) return core::Error{"PPS source: " + c.error().message};
    head = std::move(*c);
    hydra::PpsSourceOptions po;
    po.service = run + ".pps";
    po.period_ns = core::SimTime::FromSeconds(spec.timing.pps_period_s).ns;
    po.consumers = spec.spacecraft.size();
    po.consumers_timeout_ns = 60'000'000'000;
    po.fifo = o.realtime_fifo;
    auto src = hydra::PpsSource::Start(*head, po);
    if (!src.ok()) return core::Error{"PPS source: " + src.error().message};
    pps = std::move(*src);
  }

  // --view: every spacecraft process publishes its rows (live_feed.h); the observer sees them all.
  std::unique_ptr<ViewFeedObserver> viewer;
  if (o.observe) {
    auto v = ViewFeedObserver::Start((*server)->address(), run, static_cast<int>(spec.spacecraft.size()),
                                     o.observe);
    if (!v.ok()) return v.error();
    viewer = std::move(*v);
  }

  std::vector<std::string> env;
  const std::string key = std::string(kSupervisorEnv) + "=";
  for (char** e = environ; *e != nullptr; ++e)
    if (std::string_view(*e).rfind(key, 0) != 0) env.emplace_back(*e);
  env.push_back(key + std::to_string(::getpid()));
  // The run token first: getenv takes the first entry, so a token this process inherited is shadowed.
  env.insert(env.begin(), std::string(hydra::kTokenEnv) + "=" + (*server)->token());

  Children kids;
  for (const auto& s : spec.spacecraft) {
    std::vector<std::string> args = {p.executable, "spacecraft",         "--name", s.name,
                                     "--server",   (*server)->address(), "--run",  run,
                                     "--out",      o.out_dir.string()};
    if (p.resume.empty()) {
      args.push_back(resolved.string());
    } else {
      args.insert(args.end(), {"--resume", (p.resume / (s.name + ".ckpt")).string()});
    }
    if (o.checkpoint_every_s > 0)
      args.insert(args.end(), {"--checkpoint-every", fmt::format("{}", o.checkpoint_every_s)});
    if (o.fsw_processes) args.push_back("--fsw-processes");
    if (viewer) args.push_back("--view-feed");
    if (!o.interfaces_dir.empty()) args.insert(args.end(), {"--interfaces", o.interfaces_dir.string()});
    if (o.progress) args.insert(args.end(), {"--progress-lines", fmt::format("{}", o.progress_period_s)});
    Child c;
    c.name = s.name;
    auto pid = Spawn(args, env, &c.fd);
    if (!pid.ok()) return pid.error();
    c.pid = *pid;
    ::fcntl(c.fd, F_SETFL, O_NONBLOCK);
    kids.list.push_back(std::move(c));
  }

  const std::int64_t t0 = spacecraft::MonotonicNs();
  bool forwarded = false;
  std::int64_t kill_at = 0;
  double shown = -1;
  for (;;) {
    std::vector<pollfd> fds;
    for (auto& c : kids.list)
      if (c.fd >= 0) fds.push_back({c.fd, POLLIN, 0});
    if (!fds.empty())
      ::poll(fds.data(), fds.size(), 50);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    bool progressed = false;
    for (auto& c : kids.list) {
      if (c.fd < 0) continue;
      char buf[4096];
      for (;;) {
        const ssize_t n = ::read(c.fd, buf, sizeof buf);
        if (n > 0) {
          c.buf.append(buf, static_cast<std::size_t>(n));
          continue;
        }
        if (n == 0) {
          ::close(c.fd);
          c.fd = -1;
        }
        break;
      }
      for (std::size_t eol; (eol = c.buf.find('\n')) != std::string::npos;) {
        const std::string text = c.buf.substr(0, eol + 1);
        c.buf.erase(0, eol + 1);
        std::istringstream line(text);
        std::string word;
        double x = 0, y = 0, z = 0;
        if (line >> word && word == "progress") {
          if (line >> c.sim_s >> c.samples >> c.sample_true_ns >> x >> y >> z) {
            c.p = math::Vec3(x, y, z);
            progressed = true;
          }
        } else {  // what it reports (its link, its end): into logs/<name>.log
          std::ofstream(o.out_dir / "logs" / (c.name + ".log"), std::ios::app) << text;
        }
      }
    }
    for (auto& c : kids.list)
      if (!c.exited && ::waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
        c.exited = true;
        if (!(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0))
          std::fprintf(stderr, "fast run: spacecraft process '%s' (pid %d) %s\n", c.name.c_str(), c.pid,
                       DescribeStatus(c.status).c_str());
      }
    // Ctrl-C, or the viewer's stop: every process ends at its next chunk.
    if (((o.stop && o.stop->load()) || (viewer && viewer->stop_requested())) && !forwarded) {
      forwarded = true;
      kill_at = spacecraft::MonotonicNs() + 10'000'000'000;
      for (auto& c : kids.list)
        if (!c.exited) ::kill(c.pid, SIGTERM);
    }
    if (forwarded && spacecraft::MonotonicNs() > kill_at)
      for (auto& c : kids.list)
        if (!c.exited) ::kill(c.pid, SIGKILL);
    if (progressed && o.progress) {
      // The slowest process's time; the formation error when every live one is at one sample.
      Progress pr;
      pr.duration_s = spec.duration_s;
      pr.sim_s = spec.duration_s;
      std::vector<const Child*> live;
      for (const auto& c : kids.list)
        if (!c.exited) {
          pr.sim_s = std::min(pr.sim_s, c.sim_s);
          live.push_back(&c);
        }
      pr.wall_s = static_cast<double>(spacecraft::MonotonicNs() - t0) * 1e-9;
      if (spec.formation.present && live.size() == kids.list.size()) {
        bool same = true;
        for (const auto* c : live) same = same && c->samples == live[0]->samples && c->samples > 0;
        if (same) {
          const auto L = static_cast<std::size_t>(spec.formation.leader);
          const auto ref = spec.formation.Reference(static_cast<double>(kids.list[L].sample_true_ns) * 1e-9);
          double sq = 0;
          int k = 0;
          for (std::size_t i = 0; i < kids.list.size(); ++i) {
            if (i == L) continue;
            sq += ((kids.list[i].p - kids.list[L].p) - (ref[i] - ref[L])).squaredNorm();
            ++k;
          }
          pr.formation_error_m = k ? std::sqrt(sq / k) : 0.0;
        }
      }
      if (pr.sim_s > shown) {
        shown = pr.sim_s;
        o.progress(pr);
      }
    }
    bool all = true;
    for (const auto& c : kids.list) all = all && c.exited;
    if (all) break;
  }
  KillStrays();
  if (viewer) viewer->Stop();
  if (pps) {
    pps->Stop();
    const std::string why = pps->setup_message();
    if (!why.empty()) std::fprintf(stderr, "fast run: %s\n", why.c_str());
  }
  pps.reset();
  head.reset();
  server->reset();
  RemoveShm(Sanitize(run, false), ::getpid());
  if (forwarded) return core::Error{"interrupted"};

  std::string failures;
  for (const auto& c : kids.list)
    if (!(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0))
      failures += fmt::format("{}'{}' {}", failures.empty() ? "" : ", ", c.name, DescribeStatus(c.status));
  auto merged = MergeRun(o.out_dir, &spec);
  if (!merged.ok())
    return core::Error{failures.empty() ? merged.error().message
                                        : fmt::format("every spacecraft process failed: {}", failures)};
  return merged;
}

}  // namespace fast::run
