// The scenario of the custom-device example (until a scenario loader can name custom devices, this
// program is the scenario): a 150 kg spacecraft in deep space spinning at 8 deg/s about its body y
// axis, carrying the user's SunSensor (20 Hz, sun along inertial +z, 57 deg half-angle field of view)
// and a stock fast::devices::Gyro (100 Hz), run through the device tick loop of
// fast/devices/device.h for 10 simulated seconds with RK4 at 1 ms. A dropout fault blanks the sun
// sensor over [2 s, 3 s) and a bias step of 0.5 deg on alpha starts at 5 s.
//
// Checked against the analytic motion R_WB(t) = Ry(w t), so that the Sun in sensor axes is
// (-sin wt, 0, cos wt): alpha = -w t, beta = 0, in view while w t < 57 deg. Exits 1 if a check fails.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "fast/devices/inertial.h"
#include "fast/dynamics/model.h"
#include "fast/integrate/integrator.h"
#include "fast/integrate/multibody_system.h"
#include "sun_sensor.h"

namespace {

namespace fd = fast::devices;
using fast::core::SimTime;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kSpin = 8 * kDeg;  // rad/s about body y
constexpr double kFovDeg = 57;
constexpr double kNoiseDeg = 0.05;
constexpr double kBiasStepDeg = 0.5;
constexpr std::int64_t kTicks = 10000;  // 10 s of 1 ms ticks
constexpr int kSunDivider = 50;         // 20 Hz
constexpr int kGyroDivider = 10;        // 100 Hz
const SimTime kDropoutStart = SimTime::Seconds(2), kDropoutEnd = SimTime::Seconds(3);
const SimTime kBiasStart = SimTime::Seconds(5);

int g_failures = 0;

void Check(bool ok, const std::string& what) {
  std::printf("  [%s] %s\n", ok ? "ok" : "FAIL", what.c_str());
  if (!ok) ++g_failures;
}

std::string Format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

fast::dynamics::Model BuildSpacecraft() {
  fast::dynamics::ModelBuilder mb;
  fast::dynamics::BodySpec bus;
  bus.name = "bus";
  bus.parent = "ground";
  bus.mass = 150;
  bus.inertia = fd::Vec3(40, 50, 60).asDiagonal();  // kg m^2, principal: a spin about y is steady
  bus.joint.type = "free";
  mb.AddBody(bus);
  fast::dynamics::NodeSpec sun;
  sun.name = "sun_sensor";
  sun.body = "bus";
  sun.T_BN.p = fd::Vec3(0.5, 0.0, 0.4);  // boresight = body +z
  mb.AddNode(sun);
  fast::dynamics::NodeSpec imu;
  imu.name = "gyro";
  imu.body = "bus";
  mb.AddNode(imu);
  mb.SetEnvironment(fast::dynamics::Environment::None());
  auto m = mb.Compile();
  if (!m.ok()) {
    std::fprintf(stderr, "model refused: %s\n", m.error().message.c_str());
    std::exit(1);
  }
  return std::move(m).value();
}

}  // namespace

int main() {
  const fast::dynamics::Model model = BuildSpacecraft();
  fast::integrate::MultibodySystem sys(model);
  fast::dynamics::State s0 = fast::dynamics::State::Zero(model);
  s0.u[1] = kSpin;  // free joint: u = [w in body axes, v]
  sys.SetState(s0);

  // ---- The user's device ----
  example::SunSensorParams sp;
  sp.config.name = "fss";
  sp.config.node = "sun_sensor";
  sp.config.device_id = 7;
  sp.config.spacecraft_id = 1;
  sp.config.run_seed = 20240611;
  sp.config.rate.divider = kSunDivider;
  sp.sun_direction_W = fd::Vec3::UnitZ();
  sp.fov_half_angle_deg = kFovDeg;
  sp.noise_deg = kNoiseDeg;

  std::printf("parameter checks:\n");
  {
    example::SunSensorParams bad = sp;
    bad.fov_half_angle_deg = 95;
    auto r = example::SunSensor::Create(model, bad);
    Check(!r.ok() && r.error().message.find("fov_half_angle_deg") != std::string::npos,
          "refused: " + (r.ok() ? std::string("(accepted)") : r.error().message));
    bad = sp;
    bad.config.node = "nowhere";
    auto r2 = example::SunSensor::Create(model, bad);
    Check(!r2.ok(), "refused: " + (r2.ok() ? std::string("(accepted)") : r2.error().message));
  }
  auto created = example::SunSensor::Create(model, sp);
  if (!created.ok()) {
    std::fprintf(stderr, "%s\n", created.error().message.c_str());
    return 1;
  }

  // ---- A stock device ----
  fd::GyroParams gp;
  gp.config.name = "gyro";
  gp.config.node = "gyro";
  gp.config.device_id = 8;
  gp.config.spacecraft_id = 1;
  gp.config.run_seed = sp.config.run_seed;
  gp.config.rate.divider = kGyroDivider;
  gp.noise.arw_deg_per_rth = 0.05;
  auto gyro_created = fd::Gyro::Create(model, gp);
  if (!gyro_created.ok()) {
    std::fprintf(stderr, "%s\n", gyro_created.error().message.c_str());
    return 1;
  }

  fd::DeviceSet devices;
  auto sun = devices.Add(std::move(created).value());
  auto gyro = devices.Add(std::move(gyro_created).value());

  fd::Fault dropout;
  dropout.kind = fd::FaultKind::kDropout;
  dropout.start = kDropoutStart;
  dropout.end = kDropoutEnd;
  fd::Fault bias;
  bias.kind = fd::FaultKind::kBiasStep;
  bias.start = kBiasStart;
  bias.value = fd::Vec3(kBiasStepDeg * kDeg, 0, 0);
  fd::Fault wrong;
  wrong.kind = fd::FaultKind::kThrusterStuckOn;
  {
    const fast::core::Status st = sun->ScheduleFault(wrong);
    Check(!st.ok(), "refused: " + (st.ok() ? std::string("(accepted)") : st.message()));
  }
  if (!sun->ScheduleFault(dropout).ok() || !sun->ScheduleFault(bias).ok()) {
    std::fprintf(stderr, "faults refused\n");
    return 1;
  }

  fast::integrate::IntegratorOptions io;
  io.method = "rk4";
  auto integ = fast::integrate::MakeIntegrator(io);
  if (!integ.ok()) {
    std::fprintf(stderr, "%s\n", integ.error().message.c_str());
    return 1;
  }

  // ---- The tick loop (fast/devices/device.h) ----
  struct SunRecord {
    double t, alpha, beta;
    bool in_fov;
  };
  std::vector<SunRecord> sun_samples;
  std::vector<double> gyro_y;
  double gyro_x_sum = 0, gyro_z_sum = 0;
  for (std::int64_t tick = 0; tick < kTicks; ++tick) {
    devices.Sample(sys, tick);  // 1. due devices read the state at the start of the tick
    // 2. "flight software": read the samples written at this tick
    if (sun->sample().tick == tick) {
      const auto& smp = sun->sample();
      sun_samples.push_back({smp.time.seconds(), smp.alpha_rad, smp.beta_rad, smp.sun_in_fov});
    }
    if (gyro->sample().tick == tick) {
      gyro_y.push_back(gyro->sample().rate_rad_s[1]);
      gyro_x_sum += gyro->sample().rate_rad_s[0];
      gyro_z_sum += gyro->sample().rate_rad_s[2];
    }
    devices.PrepareStep(sys, tick);  // 3. actuators fix their loads (none here)
    const fast::core::Status st = sys.Advance(**integ, fast::core::kTick);  // 4.
    if (!st.ok()) {
      std::fprintf(stderr, "advance failed: %s\n", st.message().c_str());
      return 1;
    }
  }

  // ---- Analytic expectations ----
  int due = 0, expected_given = 0, expected_in_fov = 0;
  for (std::int64_t tick = 0; tick < kTicks; tick += kSunDivider) {
    ++due;
    const SimTime t = fast::core::kTick * tick;
    if (t >= kDropoutStart && t < kDropoutEnd) continue;
    ++expected_given;
    if (kSpin * t.seconds() < kFovDeg * kDeg) ++expected_in_fov;
  }
  int in_fov = 0, n_before = 0, n_after = 0;
  double sum_before = 0, sum2_before = 0, sum_after = 0, sum_beta = 0, sum2_beta = 0;
  for (const SunRecord& r : sun_samples) {
    if (!r.in_fov) continue;
    ++in_fov;
    const double e = r.alpha - (-kSpin * r.t);  // residual about the analytic angle
    if (r.t < kBiasStart.seconds()) {
      ++n_before;
      sum_before += e;
      sum2_before += e * e;
    } else {
      ++n_after;
      sum_after += e;
    }
    sum_beta += r.beta;
    sum2_beta += r.beta * r.beta;
  }
  const double sigma = kNoiseDeg * kDeg;
  const double mean_before = sum_before / n_before, mean_after = sum_after / n_after;
  const double rms_before = std::sqrt(sum2_before / n_before), rms_beta = std::sqrt(sum2_beta / in_fov);

  std::printf("sun sensor (20 Hz, %d due over %.0f s):\n", due, static_cast<double>(kTicks) * 1e-3);
  Check(static_cast<int>(sun_samples.size()) == expected_given,
        Format("%.0f samples given, expected %.0f (the dropout blanks 20)", double(sun_samples.size()),
               expected_given));
  Check(in_fov == expected_in_fov,
        Format("%.0f with the Sun in view, expected %.0f (w t < 57 deg until t = 7.125 s)", in_fov,
               expected_in_fov));
  // Means within 4 standard errors; RMS within 30% of sigma (its standard error is 1/sqrt(2n): 8% at
  // the 80 samples before the bias step, so about 4 standard errors).
  Check(std::abs(mean_before) < 4 * sigma / std::sqrt(n_before),
        Format("alpha - (-w t) before the bias step: mean %.2e rad (bound %.2e, %.0f samples)", mean_before,
               4 * sigma / std::sqrt(n_before), n_before));
  Check(std::abs(rms_before / sigma - 1) < 0.3,
        Format("alpha residual RMS %.3e rad, configured sigma %.3e rad", rms_before, sigma));
  Check(std::abs(mean_after - kBiasStepDeg * kDeg) < 4 * sigma / std::sqrt(n_after),
        Format("after the 0.5 deg bias step at 5 s: mean residual %.5f deg (%.0f samples)", mean_after / kDeg,
               n_after));
  Check(std::abs(sum_beta / in_fov) < 4 * sigma / std::sqrt(in_fov) && std::abs(rms_beta / sigma - 1) < 0.3,
        Format("beta: mean %.2e rad, RMS %.3e rad (analytic 0)", sum_beta / in_fov, rms_beta));
  const auto& log = sun->fault_log();
  const bool log_ok = log.size() == 3 && log[0].kind == fd::FaultKind::kDropout && log[0].started &&
                      log[0].time == kDropoutStart && log[1].kind == fd::FaultKind::kDropout &&
                      !log[1].started && log[1].time == kDropoutEnd &&
                      log[2].kind == fd::FaultKind::kBiasStep && log[2].time == kBiasStart;
  Check(log_ok, Format("fault log: %.0f events (dropout 2.000 s to 3.000 s, bias step at 5.000 s)",
                       static_cast<double>(log.size())));

  std::vector<std::string> columns;
  sun->TelemetryNames(columns);
  double row[3];
  sun->Telemetry(row);
  Check(static_cast<int>(columns.size()) == sun->telemetry_width() && columns[1] == "alpha_rad" &&
            row[0] == 0.0,
        "telemetry columns " + columns[0] + ", " + columns[1] + ", " + columns[2] +
            Format(" (last sample: %.0f, %.0f, %.0f: the Sun has left the view)", row[0], row[1], row[2]));

  const double n_gyro = static_cast<double>(gyro_y.size());
  double mean_y = 0;
  for (double y : gyro_y) mean_y += y / n_gyro;
  const double gyro_sigma = gp.noise.arw_deg_per_rth * kDeg / 60.0 / std::sqrt(kGyroDivider * 1e-3);
  std::printf("gyro (100 Hz, white noise %.2e rad/s per sample):\n", gyro_sigma);
  Check(gyro_y.size() == 1000, Format("%.0f samples, expected 1000", n_gyro));
  Check(std::abs(mean_y - kSpin) < 4 * gyro_sigma / std::sqrt(n_gyro),
        Format("mean rate about y %.7f rad/s, spin %.7f rad/s", mean_y, kSpin));
  Check(std::abs(gyro_x_sum / n_gyro) < 4 * gyro_sigma / std::sqrt(n_gyro) &&
            std::abs(gyro_z_sum / n_gyro) < 4 * gyro_sigma / std::sqrt(n_gyro),
        Format("mean rates about x and z %.2e, %.2e rad/s (analytic 0)", gyro_x_sum / n_gyro,
               gyro_z_sum / n_gyro));

  std::printf("%s\n",
              g_failures ? "custom-device example: FAILED" : "custom-device example: all checks passed");
  return g_failures ? 1 : 0;
}
