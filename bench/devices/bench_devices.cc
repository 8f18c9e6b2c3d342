// Device benchmark: cost per sample of each device type, and the whole device set of one
// Formation Control Testbed robot at its rates against that robot's bare dynamics step.
//
// Robot (assumed figures: /work/shared/reference/parameters.md publishes none): a 300 kg translation
// platform on a planar joint over a 1 g floor carrying, on a spherical joint at a bearing 0.6 m up, a
// 100 kg attitude platform balanced about the bearing; 6 degrees of freedom, RK4 at 1 ms. On the
// attitude platform: 16 cold-gas thrusters (0.5 N, Isp 60 s, valve delays 2 ms / 1 ms) in four
// clusters of four at 0.6 m, 3 reaction wheels on the body axes, a gyro triad at 1 kHz, a star
// tracker at 10 Hz; wheel and thruster telemetry at 100 Hz. A flight-software stand-in at 100 Hz
// sets new wheel torques and fires 4 ms pulses on 2 of the 16 thrusters at every control tick.
//
// What is timed (Google Benchmark, CPU time, medians of --benchmark_repetitions, 7 by default):
//   device/<type>     one Sample + PrepareStep of one device (divider 1, a new tick each call, the
//                     robot in a moving state; thruster pulsed and wheel commanded every 10 calls).
//                     PrepareStep's "changed" answer is returned but no derivative refresh is made:
//                     that belongs to the set (DeviceSet::PrepareStep), timed below.
//   eval/<type>       AddLoads + Derivatives of a continuous device for one derivative evaluation.
//   step/bare         MultibodySystem::Advance (RK4, 1 ms) of the robot with nothing attached.
//   step/<type>       the same with one wheel or one (open) thruster attached; step_ns in the JSON is
//                     the difference to step/bare. It includes what the system pays per evaluation
//                     as soon as any continuous model is attached (an extra ForwardKinematics, a copy
//                     of the Loads), which step/null_model (a model that does nothing) isolates.
//   fct/bare_tick     one 1 ms tick of the robot without devices (= step/bare on the same loop).
//   fct/full_tick     one tick with the device set: DeviceSet::Sample, the stand-in's commands,
//                     DeviceSet::PrepareStep (with its derivative refreshes) and Advance.
//   fct/devices_only  the same without Advance (the state does not move): the direct device work.
// The fct loops run a 1000-tick cycle (every rate's phase) and reset the state every 1000 ticks
// outside the timing. Device set cost per tick = full_tick - bare_tick.
//
// Usage: bench_devices [--json PATH] [benchmark flags]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"
#include "fast/dynamics/model.h"
#include "fast/integrate/integrator.h"
#include "fast/integrate/multibody_system.h"

namespace fast::bench {
namespace {

namespace fd = devices;
using dynamics::Transform;
using math::Vec3;

constexpr int kThrusters = 16;
constexpr int kWheels = 3;

// ---- The robot ----

std::string Indexed(const char* prefix, int i) {
  std::string s(prefix);
  s.append(std::to_string(i));
  return s;
}

Vec3 ThrusterPosition(int j) {
  const double phi = std::numbers::pi / 4 + std::numbers::pi / 2 * (j / 4);
  return {0.6 * std::cos(phi), 0.6 * std::sin(phi), 0.0};
}
Vec3 ThrusterDirection(int j) {
  const Vec3 dirs[4] = {Vec3::UnitX(), -Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitY()};
  return dirs[j % 4];
}

dynamics::Model MakeRobot() {
  dynamics::ModelBuilder mb;
  dynamics::BodySpec platform;
  platform.name = "platform";
  platform.parent = "ground";
  platform.mass = 300;
  platform.inertia = Vec3(40, 40, 70).asDiagonal();
  platform.joint.type = "planar";  // x, y on the floor and the rotation about the vertical
  mb.AddBody(platform);
  dynamics::NodeSpec bearing;
  bearing.name = "bearing";
  bearing.body = "platform";
  bearing.T_BN.p = Vec3(0, 0, 0.6);
  mb.AddNode(bearing);
  dynamics::BodySpec att;
  att.name = "attitude";
  att.parent = "platform";
  att.mass = 100;
  att.inertia = Vec3(12, 13, 18).asDiagonal();  // about the bearing (balanced: centre of mass there)
  att.joint.type = "spherical";
  att.joint.parent_node = "bearing";
  mb.AddBody(att);
  auto node = [&](const std::string& name, const Vec3& p) {
    dynamics::NodeSpec n;
    n.name = name;
    n.body = "attitude";
    n.T_BN.p = p;
    mb.AddNode(n);
  };
  for (int j = 0; j < kThrusters; ++j) node(Indexed("jet", j), ThrusterPosition(j));
  for (int i = 0; i < kWheels; ++i) node(Indexed("rw", i), 0.2 * Vec3::Unit(i));
  node("imu", Vec3(0.1, 0.05, 0.2));
  node("st", Vec3(-0.1, 0.2, 0.3));
  node("retro", Vec3(0.4, 0.0, 0.1));
  mb.SetEnvironment(dynamics::Environment::Uniform(Vec3(0, 0, -9.80665)));
  auto m = mb.Compile();
  FAST_CHECK(m.ok(), "robot model refused");
  return std::move(m).value();
}

const dynamics::Model& Robot() {
  static const dynamics::Model m = MakeRobot();
  return m;
}

// A moving state: drifting on the floor, turning slowly on the bearing.
dynamics::State MovingState(double x0) {
  dynamics::State s = dynamics::State::Zero(Robot());
  s.q << x0, 0.2, 0.1, 0.05, -0.03, 0.1;
  s.u << 0.01, 0.005, 0.002, 0.01, -0.02, 0.03;
  return s;
}

std::unique_ptr<integrate::Integrator> Rk4() {
  auto integ = integrate::MakeIntegrator({.method = "rk4"});
  FAST_CHECK(integ.ok(), "rk4 refused");
  return std::move(integ).value();
}

fd::DeviceConfig Config(const char* name, const std::string& node, std::uint32_t id, int divider) {
  fd::DeviceConfig c;
  c.name = name;
  c.node = node;
  c.device_id = id;
  c.spacecraft_id = 1;
  c.run_seed = 42;
  c.rate.divider = divider;
  return c;
}

fd::GyroParams GyroP(int divider) {
  fd::GyroParams p;
  p.config = Config("gyro", "imu", 20, divider);
  p.noise = {0.01, 0.05, 100, 0.01};
  p.scale_factor_ppm = Vec3(50, -30, 20);
  p.misalignment_rad << 0, 1e-4, -2e-4, 1e-4, 0, 3e-4, -2e-4, 3e-4, 0;
  p.resolution_rad_s = 1e-7;
  p.range_rad_s = 5;
  return p;
}
fd::AccelerometerParams AccelP(int divider) {
  fd::AccelerometerParams p;
  p.config = Config("accel", "imu", 21, divider);
  p.noise = {1e-4, 2e-5, 60, 1e-6};
  p.scale_factor_ppm = Vec3(100, 80, -60);
  p.resolution_m_s2 = 1e-6;
  p.range_m_s2 = 50;
  return p;
}
fd::ImuParams ImuP(int divider) {
  fd::ImuParams p;
  p.config = Config("imu", "imu", 22, divider);
  p.gyro = GyroP(divider);
  p.accelerometer = AccelP(divider);
  return p;
}
fd::StarTrackerParams StarP(int divider) {
  fd::StarTrackerParams p;
  p.config = Config("star", "st", 23, divider);
  p.cross_boresight_noise_arcsec = 5;
  p.about_boresight_noise_arcsec = 30;
  p.bias_arcsec = Vec3(1, -2, 3);
  return p;
}
fd::ReactionWheelParams WheelP(int i, int divider) {
  fd::ReactionWheelParams p;
  p.config = Config("rw", Indexed("rw", i), 30 + i, divider);
  p.config.name = Indexed("rw", i);
  p.spin_axis = Vec3::Unit(i);
  p.inertia_kg_m2 = 0.02;
  p.max_torque_N_m = 0.1;
  p.max_speed_rad_s = 600;
  p.viscous_friction_N_m_s = 1e-5;
  p.coulomb_friction_N_m = 1e-3;
  p.initial_speed_rad_s = 100;
  return p;
}
fd::ThrusterParams JetP(int j, int divider) {
  fd::ThrusterParams p;
  p.config = Config("jet", Indexed("jet", j), 40 + j, divider);
  p.config.name = Indexed("jet", j);
  p.thrust_N = 0.5;
  p.isp_s = 60;
  p.direction = ThrusterDirection(j);
  p.thrust_scale_error = 0.01;
  p.misalignment_rad = Vec3(1e-3, -1e-3, 0);
  p.opening_delay_s = 0.002;
  p.closing_delay_s = 0.001;
  p.minimum_impulse_bit_N_s = 1e-3;
  p.propellant_kg = 5;
  return p;
}

template <typename T>
std::shared_ptr<T> Made(core::Result<std::shared_ptr<T>> r) {
  if (!r.ok()) std::fprintf(stderr, "bench_devices: %s\n", r.error().message.c_str());
  FAST_CHECK(r.ok(), "benchmark device refused");
  return std::move(r).value();
}

// ---- Per device ----

enum class Kind { kGyro, kAccelerometer, kImu, kStarTracker, kRelative, kMetrology, kWheel, kThruster };
struct KindInfo {
  Kind kind;
  const char* name;
};
constexpr KindInfo kKinds[] = {{Kind::kGyro, "gyro"},
                               {Kind::kAccelerometer, "accelerometer"},
                               {Kind::kImu, "imu"},
                               {Kind::kStarTracker, "star_tracker"},
                               {Kind::kRelative, "relative_sensor"},
                               {Kind::kMetrology, "optical_metrology"},
                               {Kind::kWheel, "reaction_wheel"},
                               {Kind::kThruster, "thruster"}};

// One robot with one device, and a second robot the relative sensors look at.
struct OneDevice {
  explicit OneDevice(Kind kind) : sys(Robot()), other(Robot()) {
    sys.SetState(MovingState(0));
    other.SetState(MovingState(5));
    source.Add(2, &other);
    const dynamics::Model& m = Robot();
    switch (kind) {
      case Kind::kGyro:
        device = Made(fd::Gyro::Create(m, GyroP(1)));
        break;
      case Kind::kAccelerometer:
        device = Made(fd::Accelerometer::Create(m, AccelP(1)));
        break;
      case Kind::kImu:
        device = Made(fd::Imu::Create(m, ImuP(1)));
        break;
      case Kind::kStarTracker:
        device = Made(fd::StarTracker::Create(m, StarP(1)));
        break;
      case Kind::kRelative: {
        fd::RelativeSensorParams p;
        p.config = Config("rel", "retro", 24, 1);
        p.target_spacecraft = 2;
        p.target_node = "retro";
        p.range_noise_m = 0.01;
        p.bearing_noise_rad = 1e-3;
        p.fov_half_angle_deg = 180;
        device = Made(fd::RelativeSensor::Create(m, p, &source));
        break;
      }
      case Kind::kMetrology: {
        fd::OpticalMetrologyParams p;
        p.config = Config("om", "retro", 25, 1);
        p.target_spacecraft = 2;
        p.target_node = "retro";
        p.noise_nm = 5;
        p.bias_nm = 1;
        device = Made(fd::OpticalMetrology::Create(m, p, &source));
        break;
      }
      case Kind::kWheel:
        wheel = Made(fd::ReactionWheel::Create(m, WheelP(0, 1)));
        wheel->Attach(sys);
        device = wheel;
        break;
      case Kind::kThruster:
        jet = Made(fd::Thruster::Create(m, JetP(0, 1)));
        jet->Attach(sys);
        device = jet;
        break;
    }
  }
  integrate::MultibodySystem sys, other;
  fd::InProcessSource source;
  std::shared_ptr<fd::Device> device;
  std::shared_ptr<fd::ReactionWheel> wheel;
  std::shared_ptr<fd::Thruster> jet;
};

void DeviceSample(benchmark::State& st, Kind kind) {
  OneDevice f(kind);
  std::int64_t tick = 1;
  long given = 0;
  for (auto _ : st) {
    if (tick % 10 == 0) {
      if (f.jet) f.jet->CommandPulse(tick, 0.004);
      if (f.wheel) f.wheel->SetTorqueCommand(tick % 20 == 0 ? 0.02 : -0.02);
    }
    f.other.set_time(core::kTick * tick);  // the source serves only a state of the sample's instant
    given += f.device->Sample(f.sys, tick) ? 1 : 0;
    benchmark::DoNotOptimize(f.device->PrepareStep(f.sys, tick));
    ++tick;
  }
  if (given != st.iterations()) st.SkipWithError("the device did not give a sample on every call");
}

// AddLoads + Derivatives of one continuous device for one evaluation, at the robot's state.
void DeviceEval(benchmark::State& st, Kind kind) {
  OneDevice f(kind);
  const integrate::ContinuousModel* cm = f.wheel
                                             ? static_cast<const integrate::ContinuousModel*>(f.wheel.get())
                                             : static_cast<const integrate::ContinuousModel*>(f.jet.get());
  if (f.wheel) f.wheel->SetTorqueCommand(0.02);
  if (f.jet) f.jet->CommandOn(1);
  f.device->PrepareStep(f.sys, 1);  // a thruster fully open, a wheel with a torque
  const dynamics::Model& m = Robot();
  const int offset = m.nq() + m.nu();  // the only attached model
  const integrate::ModelContext ctx{0.0, m, f.sys.state(), f.sys.workspace(), f.sys.model_states(offset, 1)};
  dynamics::Loads loads(m);
  double xdot = 0;
  for (auto _ : st) {
    cm->AddLoads(ctx, loads);
    cm->Derivatives(ctx, {&xdot, 1});
    benchmark::DoNotOptimize(xdot);
    benchmark::ClobberMemory();
  }
}

// Resets a system to its starting point (outside the timing).
struct Restart {
  explicit Restart(const integrate::MultibodySystem& sys)
      : s0(sys.state()), x0(sys.x().data() + Robot().nq() + Robot().nu(), sys.x().data() + sys.x().size()) {}
  void operator()(integrate::MultibodySystem& sys) const {
    sys.SetState(s0);
    if (!x0.empty()) sys.SetModelStates(Robot().nq() + Robot().nu(), x0);
  }
  dynamics::State s0;
  std::vector<double> x0;
};

// A continuous model that does nothing: what the system pays for having any continuous model.
class NullModel final : public integrate::ContinuousModel {
 public:
  std::string name() const override { return "null"; }
  int num_states() const override { return 1; }
  void InitialState(std::span<double> x) const override { x[0] = 0; }
  void Derivatives(const integrate::ModelContext& ctx, std::span<double> xdot) const override {
    (void)ctx;
    xdot[0] = 0;
  }
};

// One RK4 1 ms step of the robot with nothing, one continuous device or the null model attached.
void Step(benchmark::State& st, const Kind* kind, bool null_model) {
  OneDevice f(kind ? *kind : Kind::kGyro);  // a gyro attaches nothing: the bare robot
  if (null_model) f.sys.AddContinuousModel(std::make_shared<NullModel>());
  if (f.wheel) f.wheel->SetTorqueCommand(0.02);
  if (f.jet) f.jet->CommandOn(1);
  f.device->PrepareStep(f.sys, 1);
  fd::RefreshDerivative(f.sys);
  const Restart restart(f.sys);
  auto integ = Rk4();
  FAST_CHECK(f.sys.Advance(*integ, core::kTick).ok(), "step failed");
  restart(f.sys);
  int k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(f.sys.Advance(*integ, core::kTick));
    if (++k == 1000) {
      st.PauseTiming();
      restart(f.sys);
      k = 0;
      st.ResumeTiming();
    }
  }
}

// ---- The FCT robot's device set ----

struct FctRobot {
  explicit FctRobot(bool with_devices) : sys(Robot()) {
    sys.SetState(MovingState(0));
    if (!with_devices) return;
    const dynamics::Model& m = Robot();
    for (int j = 0; j < kThrusters; ++j) {
      jets.push_back(set.Add(Made(fd::Thruster::Create(m, JetP(j, 10)))));
      jets.back()->Attach(sys);
    }
    for (int i = 0; i < kWheels; ++i) {
      wheels.push_back(set.Add(Made(fd::ReactionWheel::Create(m, WheelP(i, 10)))));
      wheels.back()->Attach(sys);
    }
    set.Add(Made(fd::Gyro::Create(m, GyroP(1))));
    set.Add(Made(fd::StarTracker::Create(m, StarP(100))));
  }
  // The flight-software stand-in: a 100 Hz control step.
  void Commands(std::int64_t tick) {
    if (jets.empty() || tick % 10 != 0) return;
    const std::int64_t k = tick / 10;
    for (int i = 0; i < kWheels; ++i)
      wheels[i]->SetTorqueCommand(0.02 * std::sin(0.1 * static_cast<double>(k) + i));
    for (int j = 0; j < kThrusters; ++j)
      if ((k + j) % 8 == 0) jets[j]->CommandPulse(tick, 0.004);
  }
  integrate::MultibodySystem sys;
  fd::DeviceSet set;
  std::vector<std::shared_ptr<fd::Thruster>> jets;
  std::vector<std::shared_ptr<fd::ReactionWheel>> wheels;
};

void FctTick(benchmark::State& st, bool with_devices, bool advance) {
  FctRobot r(with_devices);
  const Restart restart(r.sys);
  auto integ = Rk4();
  FAST_CHECK(r.sys.Advance(*integ, core::kTick).ok(), "step failed");  // sizes the stage vectors
  restart(r.sys);
  std::int64_t tick = 1;
  long samples = 0;
  for (auto _ : st) {
    if (with_devices) {
      samples += r.set.Sample(r.sys, tick);
      r.Commands(tick);
      r.set.PrepareStep(r.sys, tick);
    }
    if (advance) benchmark::DoNotOptimize(r.sys.Advance(*integ, core::kTick));
    if (++tick % 1000 == 0) {
      st.PauseTiming();
      restart(r.sys);
      st.ResumeTiming();
    }
  }
  st.counters["samples_per_tick"] = static_cast<double>(samples) / static_cast<double>(st.iterations());
}

// ---- Collecting medians ----

class CollectingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      // The median of the repetitions, or the single run when there is one repetition.
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (!median && !(r.run_type == Run::RT_Iteration && r.repetitions <= 1)) continue;
      if (r.error_occurred) continue;
      median_ns[r.run_name.function_name] = r.GetAdjustedCPUTime();  // unit: ns (set on every benchmark)
      const auto it = r.counters.find("samples_per_tick");
      if (it != r.counters.end()) samples_per_tick[r.run_name.function_name] = it->second.value;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  double Get(const std::string& name) const {
    const auto it = median_ns.find(name);
    return it == median_ns.end() ? -1 : it->second;
  }
  std::map<std::string, double> median_ns, samples_per_tick;
};

std::string Named(const char* group, const char* name) {
  std::string s(group);
  s.append("/");
  s.append(name);
  return s;
}

}  // namespace
}  // namespace fast::bench

int main(int argc, char** argv) {
  using namespace fast::bench;  // NOLINT(google-build-using-namespace)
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
  static char reps[] = "--benchmark_repetitions=7";
  static char display[] = "--benchmark_display_aggregates_only=true";
  if (!has_reps) args.push_back(reps);
  if (!has_display) args.push_back(display);
  int n_args = static_cast<int>(args.size());
  args.push_back(nullptr);

  static const Kind kWheelKind = Kind::kWheel, kJetKind = Kind::kThruster;
  for (const KindInfo& k : kKinds)
    benchmark::RegisterBenchmark(Named("device", k.name).c_str(), DeviceSample, k.kind)
        ->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("eval/reaction_wheel", DeviceEval, Kind::kWheel)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("eval/thruster", DeviceEval, Kind::kThruster)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("step/bare", Step, nullptr, false)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("step/null_model", Step, nullptr, true)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("step/reaction_wheel", Step, &kWheelKind, false)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("step/thruster", Step, &kJetKind, false)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("fct/bare_tick", FctTick, false, true)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("fct/full_tick", FctTick, true, true)->Unit(benchmark::kNanosecond);
  benchmark::RegisterBenchmark("fct/devices_only", FctTick, true, false)->Unit(benchmark::kNanosecond);

  benchmark::Initialize(&n_args, args.data());
  if (benchmark::ReportUnrecognizedArguments(n_args, args.data())) return 1;
  CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  benchmark::Shutdown();

  std::string json = "[\n";
  bool first = true;
  auto row = [&](const std::string& r) {
    json += first ? "  " : ",\n  ";
    json += r;
    first = false;
  };
  char buf[512];
  const double bare_step = rep.Get("step/bare");
  std::printf("\nmedians over repetitions (CPU time)\n");
  std::printf("%-18s %14s %14s %14s\n", "device", "ns_per_sample", "eval_ns", "step_ns");
  for (const KindInfo& k : kKinds) {
    const double ns = rep.Get(Named("device", k.name));
    if (ns < 0) continue;  // filtered out
    const double eval = rep.Get(Named("eval", k.name)), step = rep.Get(Named("step", k.name));
    if (eval >= 0 && step >= 0 && bare_step >= 0) {
      std::printf("%-18s %14.1f %14.1f %14.1f\n", k.name, ns, eval, step - bare_step);
      std::snprintf(buf, sizeof buf,
                    "{\"device\": \"%s\", \"ns_per_sample\": %.1f, \"eval_ns\": %.1f, \"step_ns\": %.1f}",
                    k.name, ns, eval, step - bare_step);
    } else {
      std::printf("%-18s %14.1f %14s %14s\n", k.name, ns, "-", "-");
      std::snprintf(buf, sizeof buf, "{\"device\": \"%s\", \"ns_per_sample\": %.1f}", k.name, ns);
    }
    row(buf);
  }
  const double null_step = rep.Get("step/null_model");
  if (null_step >= 0 && bare_step >= 0) {
    std::printf("%-18s %14s %14s %14.1f  (any continuous model: the system's own overhead)\n", "null_model",
                "-", "-", null_step - bare_step);
    std::snprintf(buf, sizeof buf, "{\"overhead\": \"null_continuous_model\", \"step_ns\": %.1f}",
                  null_step - bare_step);
    row(buf);
  }
  const double bare = rep.Get("fct/bare_tick"), full = rep.Get("fct/full_tick"),
               direct = rep.Get("fct/devices_only");
  if (bare > 0 && full > 0 && direct > 0) {
    const double cost_ns = full - bare;
    const double spt = rep.samples_per_tick["fct/full_tick"];
    std::printf("\nFCT robot, 16 thrusters + 3 wheels (100 Hz telemetry), gyro 1 kHz, star tracker 10 Hz\n");
    std::printf("  bare dynamics step (RK4, 1 ms)   %8.2f us\n", bare * 1e-3);
    std::printf("  tick with the device set         %8.2f us\n", full * 1e-3);
    std::printf("  device set per tick              %8.2f us  (%.2f%% of the 1 ms budget, %.2fx the step)\n",
                cost_ns * 1e-3, cost_ns / 1e4, cost_ns / bare);
    std::printf("  devices alone (no Advance)       %8.2f us  (%.2f samples per tick)\n", direct * 1e-3, spt);
    std::snprintf(
        buf, sizeof buf,
        "{\"set\": \"fct_robot\", \"us_per_tick\": %.3f, \"fraction_of_1khz_budget\": %.5f, "
        "\"ratio_to_dynamics_step\": %.3f, \"dynamics_step_us\": %.3f, \"tick_with_devices_us\": %.3f, "
        "\"devices_only_us_per_tick\": %.3f, \"samples_per_tick\": %.2f}",
        cost_ns * 1e-3, cost_ns / 1e6, cost_ns / bare, bare * 1e-3, full * 1e-3, direct * 1e-3, spt);
    row(buf);
  }
  json += "\n]\n";
  if (!json_path.empty()) {
    std::FILE* out = std::fopen(json_path.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "bench_devices: cannot write %s\n", json_path.c_str());
      return 1;
    }
    std::fputs(json.c_str(), out);
    std::fclose(out);
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
