// The custom-device example's program: runs a scenario whose vehicle names the user's sun sensor.
//
//   custom_device_demo [scenario.yaml]      (default: the scenario.yaml beside this file)
//
// It registers the sun sensor as device kind "sun_sensor" (sun_sensor_kind.cc), loads the scenario
// and its vehicle files (scenario::LoadScenario: any error is printed as FILE:LINE:COL and the
// program exits 2), builds each spacecraft with spacecraft::Spacecraft::Create and
// scenario::CreateDevices, schedules the scenario's faults (scenario::ScheduleFaults), and runs a
// spacecraft::Formation in lockstep for the scenario's duration. Then it checks every spacecraft
// that carries one sun sensor and one gyro against the analytic motion: a torque-free spin about a
// principal axis from the initial attitude and rate, R_WB(t) = R_WB(0) exp([w] t), evaluated at
// the integrator time of each sample, so that the Sun in sensor axes is s_N = R_WN(t)^T sun_W.
//   - sample counts: ticks run in the true duration on a drifting clock; exactly the device's rate
//     in every whole SCLK second, less the samples a dropout blanks;
//   - the Sun in view exactly while s_N is inside the field of view;
//   - residuals (alpha, beta against the analytic angles; gyro rates against w) with the mean and
//     RMS the configured noise gives, per stretch of constant fault effects;
//   - each of the scenario's faults on the sun sensor logged at, and changing the output from, the
//     first sample at or after its time (device time: tick * 1 ms);
//   - the telemetry rows and the sun sensor's columns.
// It prints a table and the checks and exits 1 if any check fails.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "fast/devices/inertial.h"
#include "fast/scenario/scenario.h"
#include "fast/scenario/wiring.h"
#include "fast/spacecraft/formation.h"
#include "sun_sensor.h"
#include "sun_sensor_kind.h"

#ifndef FAST_EXAMPLE_DIR
#define FAST_EXAMPLE_DIR "."
#endif

namespace {

namespace fd = fast::devices;
namespace fsn = fast::scenario;
namespace fsc = fast::spacecraft;
using fast::core::SimTime;
using fast::math::Mat3;
using fast::math::Vec3;

constexpr double kDeg = std::numbers::pi / 180.0;

int g_failures = 0;
// Printed after the run: the table, the residuals by fault stretch, the checks.
std::vector<std::string> g_rows, g_stretches, g_checks;

template <typename... A>
std::string Fmt(const char* fmt, A... a) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, a...);
  return buf;
}

void Check(bool ok, const std::string& what) {
  if (!ok) ++g_failures;
  g_checks.push_back(std::string(ok ? "  [ok] " : "  [FAIL] ") + what);
}

struct SunRecord {
  std::int64_t tick;
  SimTime sclk, integ, true_time;
  double alpha, beta;
  bool in_fov;
};
struct GyroRecord {
  std::int64_t tick;
  SimTime sclk, integ;
  Vec3 rate;
};

// One spacecraft of the run and what its callbacks recorded.
struct Probe {
  const fsn::SpacecraftSpec* spec = nullptr;
  fsc::Spacecraft* sc = nullptr;
  std::shared_ptr<example::SunSensor> sun;
  std::shared_ptr<fd::Gyro> gyro;
  fd::GyroParams gyro_params;
  std::vector<SunRecord> sun_log;
  std::vector<GyroRecord> gyro_log;
};

// The analytic node attitude R_WN at time t (torque-free spin about a principal axis).
Mat3 TruthR_WN(const Probe& p, const std::string& node, double t) {
  const auto& a = p.spec->initial.attitude;  // [w, x, y, z]
  const Mat3 R0 = Eigen::Quaterniond(a[0], a[1], a[2], a[3]).normalized().toRotationMatrix();
  const Vec3 w = p.spec->initial.angular_rate_rad_s;
  const Mat3 spin =
      w.norm() > 0 ? Eigen::AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix() : Mat3::Identity();
  const auto& model = *p.spec->model;
  return R0 * spin * model.node(model.FindNode(node)).T_BN.R;
}

// The scenario's faults on one device, and their combined effect at device time t.
struct Effect {
  bool dropout = false;
  double bias[2] = {0, 0};
  double factor = 1;
  unsigned active = 0;  // bit i: fault i of the list active
};
std::vector<const fsn::FaultSpec*> FaultsOn(const fsn::FormationSpec& spec, int sc, const std::string& dev) {
  std::vector<const fsn::FaultSpec*> out;
  for (const auto& f : spec.faults) {
    if (f.spacecraft_index == sc && f.device == dev) out.push_back(&f);
  }
  return out;
}
SimTime Start(const fsn::FaultSpec& f) {
  return SimTime::FromSeconds(f.at_s);
}
SimTime End(const fsn::FaultSpec& f) {
  return f.until_s ? SimTime::FromSeconds(*f.until_s) : SimTime{INT64_MAX};
}
Effect EffectAt(const std::vector<const fsn::FaultSpec*>& faults, SimTime t) {
  Effect e;
  for (size_t i = 0; i < faults.size(); ++i) {
    const fsn::FaultSpec& f = *faults[i];
    if (t < Start(f) || t >= End(f)) continue;
    e.active |= 1u << i;
    if (f.kind == fd::FaultKind::kDropout) e.dropout = true;
    if (f.kind == fd::FaultKind::kBiasStep) {
      e.bias[0] += f.value[0];
      e.bias[1] += f.value[1];
    }
    if (f.kind == fd::FaultKind::kNoiseIncrease) e.factor *= f.factor;
  }
  return e;
}
const char* KindName(fd::FaultKind k) {
  switch (k) {
    case fd::FaultKind::kDropout:
      return "dropout";
    case fd::FaultKind::kBiasStep:
      return "bias_step";
    case fd::FaultKind::kNoiseIncrease:
      return "noise_increase";
    default:
      return "other";
  }
}

// The first tick at or after device time t that is due at the rate.
std::int64_t FirstDueAtOrAfter(SimTime t, const fd::Rate& r) {
  std::int64_t n = (t.ns + fast::core::kTick.ns - 1) / fast::core::kTick.ns;
  while (n % r.divider != r.phase) ++n;
  return n;
}

// Ticks n >= 0 whose true time n ms / (1 + drift) is before T (no jitter): the oscillator's
// exact tick times, floor(n * 1 ms * 10^12 / (10^12 + drift_ppt)).
__extension__ using Int128 = __int128;  // GCC and Clang
std::int64_t TicksBefore(SimTime T, double drift_ppm) {
  const Int128 ppt = std::llround(drift_ppm * 1e6);
  const Int128 num = static_cast<Int128>(T.ns) * (static_cast<Int128>(1000000000000LL) + ppt);
  const Int128 den = static_cast<Int128>(1000000000000000000LL);  // 1 ms * 10^12
  return static_cast<std::int64_t>((num + den - 1) / den);
}

// Counts per whole SCLK second: due samples and those given, over the seconds the run covers.
struct PerSecond {
  int seconds = 0;                     // whole SCLK seconds covered
  int rate = 0;                        // due per second: 1000 / divider (rounded down)
  bool due_exact = true;               // every covered second has exactly `rate` due ticks
  bool given_exact = true;             // given = due - blanked in every covered second
  int min_clean = -1, max_clean = -1;  // given in the seconds without a dropout
};
template <typename Rec>
PerSecond CountPerSecond(const Probe& p, const std::vector<Rec>& log, const fd::Rate& rate,
                         const std::vector<const fsn::FaultSpec*>& faults) {
  PerSecond out;
  out.rate = 1000 / rate.divider;
  const fast::sclk::Sclk& clock = p.sc->clock();
  const std::int64_t n_ticks = p.sc->next_tick();
  const std::int64_t s = 1000000000;
  const std::int64_t first = (clock.Register(0).ns + s - 1) / s;
  const std::int64_t last = (clock.Register(n_ticks - 1).ns + fast::core::kTick.ns) / s;  // exclusive
  if (last <= first) return out;
  // Per whole second k in [first, last): due ticks, those a dropout blanks, samples given.
  std::vector<int> due(static_cast<size_t>(last - first)), blanked(due.size()), given(due.size());
  auto bin = [&](SimTime reg) -> int {
    const std::int64_t k = reg.ns >= 0 ? reg.ns / s : -1;
    return k >= first && k < last ? static_cast<int>(k - first) : -1;
  };
  for (std::int64_t n = 0; n < n_ticks; ++n) {
    const int b = n % rate.divider == rate.phase ? bin(clock.Register(n)) : -1;
    if (b < 0) continue;
    ++due[static_cast<size_t>(b)];
    if (EffectAt(faults, fast::core::kTick * n).dropout) ++blanked[static_cast<size_t>(b)];
  }
  for (const Rec& r : log) {
    if (const int b = bin(r.sclk); b >= 0) ++given[static_cast<size_t>(b)];
  }
  out.seconds = static_cast<int>(due.size());
  for (size_t k = 0; k < due.size(); ++k) {
    // 1000 / divider per second, or its floor or ceiling when the divider does not divide 1000.
    const bool whole = 1000 % rate.divider == 0;
    out.due_exact = out.due_exact && (due[k] == out.rate || (!whole && due[k] == out.rate + 1));
    out.given_exact = out.given_exact && given[k] == due[k] - blanked[k];
    if (blanked[k] == 0) {
      out.min_clean = out.min_clean < 0 ? given[k] : std::min(out.min_clean, given[k]);
      out.max_clean = std::max(out.max_clean, given[k]);
    }
  }
  return out;
}

std::string PerSecondText(const PerSecond& c) {
  return c.min_clean == c.max_clean ? Fmt("%d", c.min_clean) : Fmt("%d-%d", c.min_clean, c.max_clean);
}

// Residual statistics of normalised residuals z (residual / expected sigma).
struct Stats {
  int n = 0;
  double sum = 0, sum2 = 0;
  void Add(double z) {
    ++n;
    sum += z;
    sum2 += z * z;
  }
  double mean() const { return n ? sum / n : 0; }
  double rms() const { return n ? std::sqrt(sum2 / n) : 0; }
  // Mean within 4 standard errors of 0 and RMS within `rel` of 1.
  bool Consistent(double rel) const {
    return std::abs(mean()) < 4 / std::sqrt(double(n)) && std::abs(rms() - 1) < rel;
  }
};

int CheckSpacecraft(const fsn::FormationSpec& spec, int index, Probe& p) {
  const std::string& name = p.spec->name;
  const auto& sun_cfg = p.sun->config();
  const auto& gyro_cfg = p.gyro->config();
  const example::SunSensorParams& sp = p.sun->params();
  const auto faults = FaultsOn(spec, index, sun_cfg.name);
  const SimTime duration = SimTime::FromSeconds(spec.duration_s);
  const std::int64_t n_ticks = p.sc->next_tick();
  const auto& clock = p.spec->clock;

  // ---- Sun sensor: counts, view, residuals by stretch of constant fault effects ----
  int due = 0, expect_given = 0, expect_in_fov = 0;
  for (std::int64_t n = 0; n < n_ticks; ++n) {
    if (n % sun_cfg.rate.divider != sun_cfg.rate.phase) continue;
    ++due;
    if (!EffectAt(faults, fast::core::kTick * n).dropout) ++expect_given;
  }
  const double cos_fov = std::cos(sp.fov_half_angle_deg * kDeg);
  const double sigma = sp.noise_deg * kDeg;
  const Vec3 sun_W = sp.sun_direction_W.normalized();
  int in_fov = 0, view_agrees = 0;
  Stats all;
  struct Stretch {
    unsigned active;
    double factor, from_s, to_s;
    Stats z;
  };
  std::vector<Stretch> stretches;
  double max_geometry = 0;  // |measured - (analytic + bias)| / (sigma * factor), largest
  for (const SunRecord& r : p.sun_log) {
    const Vec3 s_N = TruthR_WN(p, sun_cfg.node, r.integ.seconds()).transpose() * sun_W;
    const bool truth_in_fov = s_N.z() > cos_fov;
    view_agrees += truth_in_fov == r.in_fov ? 1 : 0;
    if (truth_in_fov) ++expect_in_fov;
    if (!r.in_fov) continue;
    ++in_fov;
    const Effect e = EffectAt(faults, fast::core::kTick * r.tick);
    const double s = sigma * e.factor;
    const double za = (r.alpha - std::atan2(s_N.x(), s_N.z()) - e.bias[0]) / s;
    const double zb = (r.beta - std::atan2(s_N.y(), s_N.z()) - e.bias[1]) / s;
    max_geometry = std::max({max_geometry, std::abs(za), std::abs(zb)});
    if (stretches.empty() || stretches.back().active != e.active)
      stretches.push_back({e.active, e.factor, r.integ.seconds(), r.integ.seconds(), {}});
    stretches.back().to_s = r.integ.seconds();
    stretches.back().z.Add(za);
    stretches.back().z.Add(zb);
    all.Add(za);
    all.Add(zb);
  }
  const PerSecond sun_sec = CountPerSecond(p, p.sun_log, sun_cfg.rate, faults);

  // ---- Gyro ----
  const double gyro_sigma =
      p.gyro_params.noise.arw_deg_per_rth * kDeg / 60.0 / std::sqrt(gyro_cfg.rate.divider * 1e-3);
  int gyro_due = 0;
  for (std::int64_t n = 0; n < n_ticks; ++n) gyro_due += n % gyro_cfg.rate.divider == gyro_cfg.rate.phase;
  const auto& model = *p.spec->model;
  const Vec3 w_N =
      model.node(model.FindNode(gyro_cfg.node)).T_BN.R.transpose() * p.spec->initial.angular_rate_rad_s;
  Stats gz;
  for (const GyroRecord& r : p.gyro_log) {
    for (int k = 0; k < 3; ++k) gz.Add((r.rate[k] - w_N[k]) / gyro_sigma);
  }
  const PerSecond gyro_sec = CountPerSecond(p, p.gyro_log, gyro_cfg.rate, {});

  // ---- Table ----
  const std::string clock_text = Fmt("%+.0f ppm %+.1f ms", clock.drift_ppm, clock.offset_ms);
  g_rows.push_back(Fmt("%-10s %-17s %6lld  %-6s %3d Hz %6s %8zu %8d %+8.3f %7.3f", name.c_str(),
                       clock_text.c_str(), static_cast<long long>(n_ticks), sun_cfg.name.c_str(),
                       1000 / sun_cfg.rate.divider, PerSecondText(sun_sec).c_str(), p.sun_log.size(), in_fov,
                       all.mean(), all.rms()));
  g_rows.push_back(Fmt("%-10s %-17s %6s  %-6s %3d Hz %6s %8zu %8s %+8.3f %7.3f", "", "", "",
                       gyro_cfg.name.c_str(), 1000 / gyro_cfg.rate.divider, PerSecondText(gyro_sec).c_str(),
                       p.gyro_log.size(), "-", gz.mean(), gz.rms()));
  for (const Stretch& st : stretches) {
    std::string what;
    for (size_t i = 0; i < faults.size(); ++i) {
      if (st.active & (1u << i)) what += (what.empty() ? "" : "+") + std::string(KindName(faults[i]->kind));
    }
    g_stretches.push_back(Fmt("%-10s %-6s %5.2f-%5.2f  %-15s %7g %7d %+8.3f %7.3f", name.c_str(),
                              sun_cfg.name.c_str(), st.from_s, st.to_s, what.empty() ? "-" : what.c_str(),
                              st.factor, st.z.n, st.z.mean(), st.z.rms()));
  }

  // ---- Checks ----
  g_checks.push_back(name + ":");
  const int before = g_failures;
  if (clock.jitter_us == 0 && clock.steps.empty()) {
    // Global timing: tick n at true time n ms whatever the clock; local: when the clock ticks.
    const bool local = p.sc->options().timing == fsc::Timing::kLocal;
    const std::int64_t expect_ticks = TicksBefore(duration, local ? clock.drift_ppm : 0.0);
    Check(n_ticks == expect_ticks,
          Fmt("%lld ticks in %.3f s of true time, %s timing, clock at %+g ppm (analytic %lld)",
              static_cast<long long>(n_ticks), duration.seconds(), local ? "local" : "global",
              clock.drift_ppm, static_cast<long long>(expect_ticks)));
  }
  Check(sun_sec.seconds > 0 && sun_sec.due_exact && sun_sec.given_exact,
        Fmt("%s: %d due in each of %d whole SCLK seconds, given = due - dropout in each",
            sun_cfg.name.c_str(), sun_sec.rate, sun_sec.seconds));
  Check(static_cast<int>(p.sun_log.size()) == expect_given,
        Fmt("%s: %zu samples given of %d due (the dropouts blank %d)", sun_cfg.name.c_str(), p.sun_log.size(),
            due, due - expect_given));
  Check(view_agrees == static_cast<int>(p.sun_log.size()) && in_fov == expect_in_fov,
        Fmt("%s: %d with the Sun in view, analytic %d (within %.0f deg of the boresight)",
            sun_cfg.name.c_str(), in_fov, expect_in_fov, sp.fov_half_angle_deg));
  for (const Stretch& st : stretches) {
    if (st.z.n < 40) continue;  // too few for the statistics
    Check(st.z.Consistent(0.3), Fmt("%s %.2f-%.2f s: residual / (%.3f deg x %g) mean %+.3f (bound %.3f), rms "
                                    "%.3f (1 +- 0.3), %d angles",
                                    sun_cfg.name.c_str(), st.from_s, st.to_s, sp.noise_deg, st.factor,
                                    st.z.mean(), 4 / std::sqrt(st.z.n), st.z.rms(), st.z.n));
  }
  Check(max_geometry < 5, Fmt("%s: every in-view angle within 5 sigma of analytic + bias (largest %.2f)",
                              sun_cfg.name.c_str(), max_geometry));
  const auto& log = p.sun->fault_log();
  for (const fsn::FaultSpec* f : faults) {
    const std::int64_t on = FirstDueAtOrAfter(Start(*f), sun_cfg.rate);
    const SimTime on_t = fast::core::kTick * on;
    bool started = false, ended = !f->until_s;
    for (const auto& ev : log) {
      if (ev.kind != f->kind) continue;
      started = started || (ev.started && ev.time == on_t);
      if (f->until_s)
        ended =
            ended || (!ev.started && ev.time == fast::core::kTick * FirstDueAtOrAfter(End(*f), sun_cfg.rate));
    }
    // True time and SCLK of the tick the fault takes effect at.
    const SimTime true_on = p.sc->clock().TickTime(on);
    const SimTime sclk_on = p.sc->clock().Register(on);
    std::string seen;
    bool output_ok = true;
    if (f->kind == fd::FaultKind::kDropout) {
      // No sample inside the window; the due samples just before and at its end are given.
      const SimTime end = End(*f);
      bool inside = false, before_ok = on == 0, after_ok = !f->until_s;
      for (const SunRecord& r : p.sun_log) {
        const SimTime t = fast::core::kTick * r.tick;
        inside = inside || (t >= Start(*f) && t < end);
        before_ok = before_ok || r.tick == on - sun_cfg.rate.divider;
        if (f->until_s) after_ok = after_ok || r.tick == FirstDueAtOrAfter(end, sun_cfg.rate);
      }
      output_ok = !inside && before_ok && after_ok;
      seen = "no sample in the window, the due samples either side given";
    } else if (f->kind == fd::FaultKind::kBiasStep) {
      // The first in-view sample whose alpha (or beta) residual shows half the step is the first at
      // or after the fault's time.
      const int axis = std::abs(f->value[0]) >= std::abs(f->value[1]) ? 0 : 1;
      std::int64_t first_shift = -1;
      for (const SunRecord& r : p.sun_log) {
        if (!r.in_fov) continue;
        const Vec3 s_N = TruthR_WN(p, sun_cfg.node, r.integ.seconds()).transpose() * sun_W;
        const double res =
            (axis == 0 ? r.alpha - std::atan2(s_N.x(), s_N.z()) : r.beta - std::atan2(s_N.y(), s_N.z()));
        if (std::abs(res) > std::abs(f->value[axis]) / 2) {
          first_shift = r.tick;
          break;
        }
      }
      output_ok = first_shift == on;
      seen = Fmt("first sample shifted by > half the step at tick %lld", static_cast<long long>(first_shift));
    } else {
      seen = "effect in the residual statistics above";
    }
    Check(started && ended && output_ok,
          Fmt("%s %s at %.3f s: logged and in effect from tick %lld (device time %.3f s, SCLK %.4f s, true "
              "%.4f s); %s",
              sun_cfg.name.c_str(), KindName(f->kind), f->at_s, static_cast<long long>(on), on_t.seconds(),
              sclk_on.seconds(), true_on.seconds(), seen.c_str()));
  }
  Check(gyro_sec.seconds > 0 && gyro_sec.due_exact && gyro_sec.given_exact &&
            static_cast<int>(p.gyro_log.size()) == gyro_due,
        Fmt("%s: %d samples, %d in each of %d whole SCLK seconds", gyro_cfg.name.c_str(), gyro_due,
            gyro_sec.rate, gyro_sec.seconds));
  Check(gz.Consistent(0.1), Fmt("%s: (rate - w) / %.2e rad/s mean %+.3f (bound %.3f), rms %.3f (1 +- 0.1)",
                                gyro_cfg.name.c_str(), gyro_sigma, gz.mean(), 4 / std::sqrt(gz.n), gz.rms()));
  const fsc::Telemetry& tm = p.sc->telemetry();
  const int div = p.sc->options().telemetry_divider;
  const bool has_cols = std::count(tm.columns.begin(), tm.columns.end(), sun_cfg.name + ".alpha_rad") == 1 &&
                        std::count(tm.columns.begin(), tm.columns.end(), sun_cfg.name + ".sun_in_fov") == 1;
  Check(has_cols && static_cast<std::int64_t>(tm.rows()) == (n_ticks + div - 1) / div,
        Fmt("telemetry: %zu rows (every %d ticks), %zu columns with %s.sun_in_fov, .alpha_rad, .beta_rad",
            tm.rows(), div, tm.columns.size(), sun_cfg.name.c_str()));
  return g_failures - before;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 2) {
    std::fprintf(stderr, "usage: %s [scenario.yaml]\n", argv[0]);
    return 2;
  }
  // The user's kind, before any file that names it is read.
  if (auto st = example::RegisterSunSensorKind(); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 2;
  }
  const std::string path = argc > 1 ? argv[1] : FAST_EXAMPLE_DIR "/scenario.yaml";
  auto loaded = fsn::LoadScenario(path);
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", loaded.error().message.c_str());  // FILE:LINE:COL: key '...': ...
    return 2;
  }
  const fsn::FormationSpec& spec = *loaded;
  if (spec.timing.mode != fsn::TimingSpec::Mode::kLockstep) {
    std::fprintf(stderr, "%s: this example runs lockstep only\n", spec.file.c_str());
    return 2;
  }

  fsc::FormationOptions fo;
  fo.threads = std::min<int>(2, static_cast<int>(spec.spacecraft.size()));
  fsc::Formation formation(fo);
  std::vector<std::unique_ptr<Probe>> probes;
  for (size_t i = 0; i < spec.spacecraft.size(); ++i) {
    const fsn::SpacecraftSpec& s = spec.spacecraft[i];
    auto made_sc = fsn::MakeSpacecraft(spec, s);  // the model lives in `spec`
    if (!made_sc.ok()) {
      std::fprintf(stderr, "%s\n", made_sc.error().message.c_str());
      return 2;
    }
    fsc::Spacecraft& sc = **made_sc;
    auto made = fsn::CreateDevices(s.devices, sc.system(), spec.seed, s.id, sc.devices(), &formation.board());
    if (!made.ok()) {
      std::fprintf(stderr, "%s\n", made.error().message.c_str());
      return 2;
    }
    if (auto st = fsn::ScheduleFaults(spec, static_cast<int>(i), *made); !st.ok()) {
      std::fprintf(stderr, "%s\n", st.message().c_str());
      return 2;
    }
    auto p = std::make_unique<Probe>();
    p->spec = &s;
    p->sc = &sc;
    int suns = 0, gyros = 0;
    for (const auto& d : *made) {
      if (auto sun = std::dynamic_pointer_cast<example::SunSensor>(d)) {
        ++suns;
        p->sun = sun;
      }
      if (auto gyro = std::dynamic_pointer_cast<fd::Gyro>(d)) {
        ++gyros;
        p->gyro = gyro;
      }
    }
    if (suns != 1) p->sun = nullptr;  // the checks below are for one of each
    if (gyros != 1) p->gyro = nullptr;
    if (p->gyro) p->gyro_params = std::get<fd::GyroParams>(s.FindDevice(p->gyro->name())->params);
    const std::int64_t ticks = static_cast<std::int64_t>(spec.duration_s * 1000 * 1.01) + 10;
    if (p->sun && p->gyro) {
      p->sun_log.reserve(static_cast<size_t>(ticks / p->sun->config().rate.divider + 1));
      p->gyro_log.reserve(static_cast<size_t>(ticks / p->gyro->config().rate.divider + 1));
      // Flight software would read the samples here: record those written at this tick.
      sc.On(fsc::Phase::kSensorsWritten, [q = p.get()](fsc::TickContext& c) {
        const example::SunSensorSample& m = q->sun->sample();
        if (m.tick == c.tick)
          q->sun_log.push_back(
              {c.tick, c.sclk, c.integ_time, c.true_time, m.alpha_rad, m.beta_rad, m.sun_in_fov});
        const fd::GyroSample& g = q->gyro->sample();
        if (g.tick == c.tick)
          q->gyro_log.push_back(
              {c.tick, c.sclk, c.integ_time, Vec3(g.rate_rad_s[0], g.rate_rad_s[1], g.rate_rad_s[2])});
      });
    }
    probes.push_back(std::move(p));
    if (auto st = formation.Add(std::move(*made_sc)); !st.ok()) {
      std::fprintf(stderr, "%s\n", st.message().c_str());
      return 2;
    }
  }
  if (auto st = formation.Start(); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 2;
  }
  if (auto st = formation.RunLockstep(SimTime::FromSeconds(spec.duration_s)); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 2;
  }

  std::printf(
      "scenario '%s' (%s): %zu spacecraft, %.3f s, seed %llu, %s timing%s, lockstep on %d threads, "
      "window %.0f ms\n",
      spec.name.c_str(), spec.file.c_str(), spec.spacecraft.size(), spec.duration_s,
      static_cast<unsigned long long>(spec.seed),
      spec.timing.timing == fsn::TimingSpec::Timing::kLocal ? "local" : "global",
      spec.timing.pps ? " with PPS" : "", fo.threads, formation.window().seconds() * 1e3);
  int checked = 0;
  for (size_t i = 0; i < probes.size(); ++i) {
    Probe& p = *probes[i];
    if (!p.sun || !p.gyro) {
      g_rows.push_back(p.spec->name + " (not checked: the checks need one sun sensor and one gyro)");
      continue;
    }
    ++checked;
    CheckSpacecraft(spec, static_cast<int>(i), p);
  }
  if (checked == 0) Check(false, "no spacecraft with a sun sensor and a gyro to check");
  std::printf("%-10s %-17s %6s  %-6s %6s %6s %8s %8s %8s %7s\n", "spacecraft", "clock", "ticks", "device",
              "rate", "per s", "samples", "in view", "z mean", "z rms");
  for (const std::string& row : g_rows) std::printf("%s\n", row.c_str());
  std::printf(
      "  per s: samples given in each whole SCLK second without a dropout; z: residual / configured\n"
      "  noise (x the noise factor of a fault), of alpha and beta or of the three rate axes\n");
  std::printf("%-10s %-6s %11s  %-15s %7s %7s %8s %7s\n", "spacecraft", "device", "in view (s)", "faults",
              "noise x", "angles", "z mean", "z rms");
  for (const std::string& row : g_stretches) std::printf("%s\n", row.c_str());
  std::printf("checks:\n");
  int n_checks = 0;
  for (const std::string& line : g_checks) {
    std::printf("%s\n", line.c_str());
    n_checks += line.rfind("  [", 0) == 0 ? 1 : 0;
  }
  if (g_failures)
    std::printf("custom-device example: %d of %d checks FAILED\n", g_failures, n_checks);
  else
    std::printf("custom-device example: all %d checks passed\n", n_checks);
  return g_failures ? 1 : 0;
}
