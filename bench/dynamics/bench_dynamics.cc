// FAST forward dynamics and one RK4 step against Simbody 3.7 on the same models, in the same run.
//
// Models (uniform 1 g, random valid mass properties and joint frames, random q, u and joint torques,
// fixed seeds): a single free body; a 7-link pin chain; a free base with a 6-link pin chain; a
// 30-body tree (free root, random parents, pin/slider/ball joints).
//
// What is timed per iteration:
//   FAST forward dynamics  dynamics::ForwardDynamics(model, state, loads, ws): kinematics, loads and
//                          the articulated-body algorithm from q, u.
//   Simbody forward dyn.   state.updQ() (marks q changed, as a new q would) + realize(Acceleration).
//                          (State::invalidateAllCacheAtOrAbove(Position) is not enough: Simbody then
//                          skips work and times about half as long as after a real q change.)
//   FAST RK4 step          integrate::MultibodySystem::Advance with MakeIntegrator("rk4"), dt = 1 ms
//                          (4 derivative evaluations + the refresh of accelerations at the new state).
//   Simbody RK4 step       hand-written classical RK4 on Simbody's state (simbody_mirror.h Rk4Step):
//                          4 realize(Acceleration) (the first cached from the previous step's final
//                          one), quaternion renormalisation, and a final realize(Acceleration).
//   The RK4 rows run gravity only (no joint torques) so the motion stays bounded over the run.
// Reported: medians over repetitions (default --benchmark_repetitions=5) of the time per call.
// fast_ns and simbody_ns (and the ratio) are CPU time: the run is single-threaded and CPU time leaves
// out the time a shared VM gives the core to other work. Wall-clock medians are in *_real_ns.
//
// Heap allocations are counted in this process: a global operator new override counts `new`, and
// malloc/calloc/realloc are interposed (forwarding to glibc) because Eigen's dynamic matrices use
// malloc, not new. allocs_per_call = heap allocations (malloc level, so new is included) during the
// timing loop / iterations.
//
// Usage: bench_dynamics [--json PATH] [benchmark flags]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "fast/dynamics/model.h"
#include "fast/dynamics/multibody.h"
#include "fast/integrate/integrator.h"
#include "fast/integrate/multibody_system.h"
#include "fast/math/rotation.h"
#include "tests/simbody/simbody_mirror.h"

// ---- Allocation counting ----

namespace {
std::atomic<long> g_mallocs{0};  // malloc, calloc, realloc (operator new lands here too)
std::atomic<long> g_news{0};     // operator new / new[]
}  // namespace

extern "C" {
// glibc's own allocator entry points, which the interposed functions below forward to.
// NOLINTBEGIN(bugprone-reserved-identifier)
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);
// NOLINTEND(bugprone-reserved-identifier)

void* malloc(std::size_t size) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void free(void* p) noexcept {
  __libc_free(p);
}
}

void* operator new(std::size_t size) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

namespace fast::bench {
namespace {

using dynamics::Model;
using math::Mat3;
using math::Vec3;

// ---- Models ----

// prefix + name (written out: GCC 12 -O3 gives a false -Wrestrict on const char* + std::string).
std::string Prefixed(const char* prefix, const std::string& name) {
  std::string s(prefix);
  s.append(name);
  return s;
}

std::string BodyName(int k) {
  return Prefixed("b", std::to_string(k));
}

struct Rng {
  explicit Rng(std::uint64_t seed) : gen(seed) {}
  double Uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(gen); }
  int Int(int a, int b) { return std::uniform_int_distribution<int>(a, b)(gen); }
  Vec3 Vec(double s) { return {Uniform(-s, s), Uniform(-s, s), Uniform(-s, s)}; }
  math::Vec4 Quat() {
    std::normal_distribution<double> n;
    math::Vec4 q(n(gen), n(gen), n(gen), n(gen));
    return q / q.norm();
  }
  math::Transform Pose(double s) { return {math::QuatToRot(Quat()), Vec(s)}; }
  std::mt19937_64 gen;
};

dynamics::BodySpec RandomBody(Rng& rng, const std::string& name, const std::string& parent,
                              const char* joint) {
  dynamics::BodySpec b;
  b.name = name;
  b.parent = parent;
  b.mass = rng.Uniform(0.5, 5.0);
  b.com = rng.Vec(0.3);
  // Principal moments from positive second moments: the triangle inequality holds.
  const Vec3 s(rng.Uniform(0.05, 0.5), rng.Uniform(0.05, 0.5), rng.Uniform(0.05, 0.5));
  const Mat3 R = math::QuatToRot(rng.Quat());
  const Mat3 I = b.mass * R * Vec3(s[1] + s[2], s[0] + s[2], s[0] + s[1]).asDiagonal() * R.transpose();
  b.inertia = 0.5 * (I + I.transpose());
  b.joint.type = joint;
  b.joint.T_PF = rng.Pose(0.5);
  b.joint.T_BM = rng.Pose(0.3);
  return b;
}

// root_joint with n_links pin links below it in a chain (tree_size 0), or a random tree.
Model MakeModel(const char* root_joint, int n_links, int tree_size, std::uint64_t seed) {
  Rng rng(seed);
  dynamics::ModelBuilder builder;
  builder.AddBody(RandomBody(rng, "b0", "ground", root_joint));
  if (tree_size == 0) {
    for (int k = 1; k <= n_links; ++k) {
      builder.AddBody(RandomBody(rng, BodyName(k), BodyName(k - 1), "pin"));
    }
  } else {
    const char* types[] = {"pin", "slider", "ball"};
    for (int k = 1; k < tree_size; ++k) {
      builder.AddBody(RandomBody(rng, BodyName(k), BodyName(rng.Int(0, k - 1)), types[rng.Int(0, 2)]));
    }
  }
  builder.SetEnvironment(dynamics::Environment::Uniform(Vec3(0, 0, -9.80665)));
  auto m = builder.Compile();
  FAST_CHECK(m.ok(), "benchmark model refused");
  return std::move(m).value();
}

dynamics::State RandomState(const Model& m, std::uint64_t seed) {
  Rng rng(seed);
  dynamics::State s = dynamics::State::Zero(m);
  for (const dynamics::Body& b : m.bodies()) {
    double* q = s.q.data() + b.q_index;
    if (b.joint == dynamics::JointType::kBall || b.joint == dynamics::JointType::kFree) {
      const math::Vec4 quat = rng.Quat();
      for (int k = 0; k < 4; ++k) q[k] = quat[k];
      for (int k = 4; k < b.nq_joint; ++k) q[k] = rng.Uniform(-1, 1);
    } else {
      q[0] = rng.Uniform(-1, 1);
    }
  }
  for (int k = 0; k < m.nu(); ++k) s.u[k] = rng.Uniform(-1, 1);
  return s;
}

struct Case {
  std::string name;
  Model model;
  dynamics::State state;
  dynamics::Loads loads;
};

std::vector<std::unique_ptr<Case>> MakeCases() {
  struct Def {
    const char* name;
    const char* root;
    int links, tree;
  };
  const Def defs[] = {{"free_body", "free", 0, 0},
                      {"pin_chain_7", "pin", 6, 0},
                      {"free_base_6_links", "free", 6, 0},
                      {"tree_30", "free", 0, 30}};
  std::vector<std::unique_ptr<Case>> cases;
  std::uint64_t seed = 11;
  for (const Def& d : defs) {
    auto c = std::make_unique<Case>(Case{d.name, MakeModel(d.root, d.links, d.tree, seed), {}, {}});
    c->state = RandomState(c->model, seed + 1);
    c->loads = dynamics::Loads(c->model);
    Rng rng(seed + 2);
    for (int k = 0; k < c->model.nu(); ++k) c->loads.tau[k] = rng.Uniform(-1, 1);
    cases.push_back(std::move(c));
    seed += 10;
  }
  return cases;
}

// The two engines must agree on each model before their times mean anything.
void CheckAgreement(const Case& c) {
  dynamics::Workspace ws(c.model);
  dynamics::ForwardDynamics(c.model, c.state, c.loads, ws);
  simbody_mirror::Mirror mirror(c.model);
  mirror.SetState(c.state);
  mirror.SetLoads(c.loads);
  mirror.RealizeAcceleration();
  Eigen::VectorXd ud;
  mirror.UdotInFastConvention(c.state, ud);
  const double err = (ws.udot - ud).cwiseAbs().maxCoeff() / ud.cwiseAbs().maxCoeff();
  if (!(err <= 1e-9)) {
    std::fprintf(stderr, "bench_dynamics: %s: FAST and Simbody disagree (relative %g)\n", c.name.c_str(),
                 err);
    std::exit(2);
  }
}

void SetAllocCounters(benchmark::State& st, long mallocs0, long news0) {
  // Read both before touching st.counters: inserting into it allocates.
  const long mallocs = g_mallocs.load() - mallocs0, news = g_news.load() - news0;
  const double it = static_cast<double>(st.iterations());
  st.counters["allocs_per_call"] = static_cast<double>(mallocs) / it;
  st.counters["news_per_call"] = static_cast<double>(news) / it;
}

void FastForwardDynamics(benchmark::State& st, const Case* c) {
  dynamics::Workspace ws(c->model);
  dynamics::ForwardDynamics(c->model, c->state, c->loads, ws);  // warm
  const long m0 = g_mallocs.load(), n0 = g_news.load();
  for (auto _ : st) {
    dynamics::ForwardDynamics(c->model, c->state, c->loads, ws);
    benchmark::DoNotOptimize(ws.udot.data());
    benchmark::ClobberMemory();
  }
  SetAllocCounters(st, m0, n0);
}

void SimbodyForwardDynamics(benchmark::State& st, const Case* c) {
  simbody_mirror::Mirror mirror(c->model);
  mirror.SetState(c->state);
  mirror.SetLoads(c->loads);
  mirror.RealizeAcceleration();
  const long m0 = g_mallocs.load(), n0 = g_news.load();
  for (auto _ : st) {
    mirror.InvalidatePositions();
    mirror.RealizeAcceleration();
    benchmark::ClobberMemory();
  }
  SetAllocCounters(st, m0, n0);
}

constexpr double kStep = 1e-3;

void FastRk4Step(benchmark::State& st, const Case* c) {
  integrate::MultibodySystem sys(c->model);
  sys.SetState(c->state);
  sys.SetInputs(dynamics::Loads(c->model));  // gravity only: the motion stays bounded over the run
  integrate::IntegratorOptions opt;
  opt.method = "rk4";
  auto integ = integrate::MakeIntegrator(opt);
  FAST_CHECK(integ.ok(), "rk4 integrator refused");
  const core::SimTime dt = core::SimTime::FromSeconds(kStep);
  FAST_CHECK(sys.Advance(**integ, dt).ok(), "rk4 step failed");  // warm (sizes the stage vectors)
  const long m0 = g_mallocs.load(), n0 = g_news.load();
  for (auto _ : st) {
    const core::Status s = sys.Advance(**integ, dt);
    benchmark::DoNotOptimize(s);
    benchmark::ClobberMemory();
  }
  SetAllocCounters(st, m0, n0);
}

void SimbodyRk4Step(benchmark::State& st, const Case* c) {
  simbody_mirror::Mirror mirror(c->model);
  mirror.SetState(c->state);
  mirror.SetLoads(dynamics::Loads(c->model));  // gravity only, as for FAST
  mirror.Rk4Step(kStep);                       // warm
  const long m0 = g_mallocs.load(), n0 = g_news.load();
  for (auto _ : st) {
    mirror.Rk4Step(kStep);
    benchmark::ClobberMemory();
  }
  SetAllocCounters(st, m0, n0);
}

// ---- Collecting medians ----

struct Median {
  double cpu_ns = 0, real_ns = 0, allocs = 0, news = 0;
};

class CollectingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Aggregate || r.aggregate_name != "median") continue;
      Median& m = medians[r.run_name.function_name];
      m.cpu_ns = r.GetAdjustedCPUTime();  // unit: ns (set on every benchmark)
      m.real_ns = r.GetAdjustedRealTime();
      auto get = [&](const char* k) {
        const auto it = r.counters.find(k);
        return it == r.counters.end() ? 0.0 : static_cast<double>(it->second.value);
      };
      m.allocs = get("allocs_per_call");
      m.news = get("news_per_call");
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, Median> medians;
};

}  // namespace
}  // namespace fast::bench

int main(int argc, char** argv) {
  using namespace fast::bench;  // NOLINT(google-build-using-namespace)
  // --json PATH is ours; everything else goes to Google Benchmark, with repetitions defaulted.
  std::string json_path;
  std::vector<char*> args{argv[0]};
  bool has_reps = false, has_display = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
      json_path = argv[++i];
    } else if (std::strncmp(argv[i], "--json=", 7) == 0) {
      json_path = argv[i] + 7;
    } else {
      has_reps = has_reps || std::strncmp(argv[i], "--benchmark_repetitions", 23) == 0;
      has_display = has_display || std::strncmp(argv[i], "--benchmark_display_aggregates_only", 35) == 0;
      args.push_back(argv[i]);
    }
  }
  static char reps[] = "--benchmark_repetitions=5";
  static char display[] = "--benchmark_display_aggregates_only=true";
  if (!has_reps) args.push_back(reps);
  if (!has_display) args.push_back(display);
  int n_args = static_cast<int>(args.size());
  args.push_back(nullptr);

  const auto cases = MakeCases();
  for (const auto& c : cases) CheckAgreement(*c);
  std::vector<std::string> rows;
  for (const auto& c : cases) {
    rows.push_back(c->name);
    benchmark::RegisterBenchmark(Prefixed("fast/", c->name).c_str(), FastForwardDynamics, c.get())
        ->Unit(benchmark::kNanosecond);
    benchmark::RegisterBenchmark(Prefixed("simbody/", c->name).c_str(), SimbodyForwardDynamics, c.get())
        ->Unit(benchmark::kNanosecond);
  }
  const Case* rk4_case = cases[2].get();  // free base + 6 links
  const std::string rk4_row = Prefixed("rk4_step_", rk4_case->name);
  rows.push_back(rk4_row);
  benchmark::RegisterBenchmark(Prefixed("fast/", rk4_row).c_str(), FastRk4Step, rk4_case)
      ->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark(Prefixed("simbody/", rk4_row).c_str(), SimbodyRk4Step, rk4_case)
      ->Unit(benchmark::kNanosecond);

  benchmark::Initialize(&n_args, args.data());
  if (benchmark::ReportUnrecognizedArguments(n_args, args.data())) return 1;
  CollectingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  std::printf("\nmedians over repetitions, ns per call (CPU time; wall clock in brackets)\n");
  std::printf("%-28s %20s %20s %8s %12s %12s\n", "model", "fast_ns", "simbody_ns", "ratio", "fast allocs",
              "simbody allocs");
  std::string json = "[\n";
  bool first = true;
  for (const std::string& row : rows) {
    const auto f = reporter.medians.find(Prefixed("fast/", row));
    const auto s = reporter.medians.find(Prefixed("simbody/", row));
    if (f == reporter.medians.end() || s == reporter.medians.end()) continue;  // filtered out
    const Median &fm = f->second, &sm = s->second;
    const double ratio = sm.cpu_ns / fm.cpu_ns;
    char fcol[32], scol[32];
    std::snprintf(fcol, sizeof fcol, "%.0f (%.0f)", fm.cpu_ns, fm.real_ns);
    std::snprintf(scol, sizeof scol, "%.0f (%.0f)", sm.cpu_ns, sm.real_ns);
    std::printf("%-28s %20s %20s %8.2f %12.3g %12.3g\n", row.c_str(), fcol, scol, ratio, fm.allocs,
                sm.allocs);
    char buf[640];
    std::snprintf(buf, sizeof buf,
                  "%s  {\"name\": \"%s\", \"fast_ns\": %.1f, \"simbody_ns\": %.1f, \"ratio\": %.3f, "
                  "\"allocs_per_call\": %.6g, \"news_per_call\": %.6g, \"simbody_allocs_per_call\": %.6g, "
                  "\"fast_real_ns\": %.1f, \"simbody_real_ns\": %.1f}",
                  first ? "" : ",\n", row.c_str(), fm.cpu_ns, sm.cpu_ns, ratio, fm.allocs, fm.news, sm.allocs,
                  fm.real_ns, sm.real_ns);
    json += buf;
    first = false;
  }
  json += "\n]\n";
  if (!json_path.empty()) {
    std::FILE* out = std::fopen(json_path.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "bench_dynamics: cannot write %s\n", json_path.c_str());
      return 1;
    }
    std::fputs(json.c_str(), out);
    std::fclose(out);
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
