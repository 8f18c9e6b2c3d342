// Scenario files (scenarios/*.yaml): the formation, its environment, timing, links, faults and
// telemetry, read into plain structs with every reference resolved. Units are in the member names
// (and the YAML keys, which are the same words); defaults are the member initialisers. The schema
// with examples is in the README ("Scenarios").
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/devices/faults.h"
#include "fast/dynamics/model.h"
#include "fast/scenario/reader.h"
#include "fast/scenario/vehicle.h"
#include "fast/sclk/host_clock.h"
#include "fast/sclk/sclk.h"

namespace fast::scenario {

// ---- Environment ----
struct EnvironmentSpec {
  enum class Kind { kNone, kUniform, kCentralBody };
  Kind kind = Kind::kNone;             // `kind: none | uniform | central_body`
  Vec3 g_m_s2 = Vec3(0, 0, -9.80665);  // uniform: gravitational acceleration, inertial frame
  double mu_m3_s2 = 3.986004418e14;    // central_body: gravitational parameter (Earth)
  double j2 = 0.0;                     // central_body: J2, pole along inertial z
  double r_eq_m = 6378137.0;           // central_body: equatorial radius
  // A round room (the FCT's flat floor): a spacecraft whose root origin comes farther than this
  // from the inertial z axis has reached the wall (an event). 0: no wall.
  double wall_radius_m = 0;
  dynamics::Environment ToEnvironment() const;
  bool operator==(const EnvironmentSpec&) const = default;
};

// ---- Timing ----
struct TimingSpec {
  enum class Mode { kLockstep, kRealtime };
  enum class Timing { kGlobal, kLocal };
  Mode mode = Mode::kLockstep;      // `mode: lockstep | realtime`
  Timing timing = Timing::kGlobal;  // `timing: global | local` (one time signal, or each SCLK)
  int tick_ms = 1;                  // fixed: the base tick of every clock and scheduler
  int rti_divider = 1;              // flight-software interrupt every rti_divider ticks (`rti_rate_hz`)
  bool pps = true;                  // `pps.enabled`: PPS discipline of integrator time
  double pps_period_s = 1.0;        // `pps.period_s`: true time between pulses (whole ms)
  // `pps.max_rate_error`: a pulse interval whose SCLK advance is off the period by more than this
  // fraction is a clock step, not drift (the paper's +100 % clock needs more than 1).
  double pps_max_rate_error = 1e-3;
  bool operator==(const TimingSpec&) const = default;
};

// The integrator of every spacecraft's continuous state over each 1 ms tick (integrate/integrator.h).
struct IntegratorSpec {
  enum class Method { kEuler, kRk4, kCvode };
  Method method = Method::kRk4;       // `method: euler | rk4 | cvode`
  double max_step_s = 0;              // euler/rk4: steps no longer than this within a tick; 0: one step
  bool bdf = false;                   // cvode: `cvode_method: adams | bdf`
  double rtol = 1e-10, atol = 1e-12;  // cvode
  bool operator==(const IntegratorSpec&) const = default;
};

// A spacecraft's clock (sclk::SclkParams in user units).
struct ClockStepSpec {
  double at_s = 0;      // true time of the jump
  double delta_ms = 0;  // the register reads this much more from then on
  bool operator==(const ClockStepSpec&) const = default;
};
struct ClockSpec {
  double offset_ms = 0;        // register at tick 0
  double drift_ppm = 0;        // oscillator rate error
  double jitter_us = 0;        // rms timing error of each tick
  double max_drift_ppm = 1e4;  // the largest |drift_ppm| accepted (sclk::SclkParams::max_drift_ppm)
  std::vector<ClockStepSpec> steps;
  // `source: synthetic | host` (the oscillator of sclk.h, or the host's clock in real time with the
  // above on top: sclk::HostTimeline), `timebase: monotonic | realtime | monotonic_raw`,
  // `ntp_compensation` (raw timebase: remove the host's NTP-measured frequency error).
  sclk::HostSource host;
  sclk::SclkParams ToSclkParams() const;
  bool operator==(const ClockSpec&) const = default;
};

// ---- Flight software ----
struct FswSpec {
  enum class Arch { kNative, kPpc };
  enum class Host { kThread, kProcess };
  std::string program;        // "" : no flight software
  Arch arch = Arch::kNative;  // `arch: native | ppc`
  // The reflective-memory interface (interfaces/<name>.yaml); "" : the vehicle's name, or its part
  // before the first '_' when no interface has the whole name (tpf_collector -> tpf).
  std::string interface;
  Host host = Host::kThread;  // `host: thread | process`: in the simulation process, or its own
  std::map<std::string, int> rate_dividers;  // task -> ticks (`rates_hz: {task: hz}`)
  Tree parameters;                           // free-form, kept as written
  bool operator==(const FswSpec&) const = default;
};

// ---- Spacecraft ----
struct JointStateSpec {
  std::string joint;  // a joint of the vehicle
  Eigen::VectorXd q;  // its coordinates (model.h layout; SI: m, rad)
  Eigen::VectorXd u;  // its speeds
};
bool operator==(const JointStateSpec& a, const JointStateSpec& b);

// Initial state of the root joint (free, planar, translation or ball), and of any joint by name.
struct InitialStateSpec {
  Vec3 position_m = Vec3::Zero();          // root M origin in the root's F (ground) frame
  Vec4 attitude = Vec4(1, 0, 0, 0);        // R_FM as [w, x, y, z] (or `attitude_euler_deg`)
  Vec3 velocity_m_s = Vec3::Zero();        // of the root M origin, F axes
  Vec3 angular_rate_rad_s = Vec3::Zero();  // of the root body, body (M) axes
  std::vector<JointStateSpec> joints;      // `joints: {name: {q: [...], u: [...]}}`
  bool operator==(const InitialStateSpec&) const = default;
};

struct SpacecraftSpec {
  std::string name;
  std::uint32_t id = 0;                        // position in the list, from 0 (keys random streams, messages)
  std::string vehicle_file;                    // absolute, normalised (written relative to the scenario file)
  std::shared_ptr<const VehicleSpec> vehicle;  // shared by spacecraft of one vehicle file
  std::shared_ptr<const dynamics::Model> model;  // the vehicle in the scenario's environment
  InitialStateSpec initial;
  Eigen::VectorXd q0, u0;           // the initial state resolved onto the model
  std::vector<DeviceSpec> devices;  // the vehicle's, with this spacecraft's overrides and targets
  ClockSpec clock;
  FswSpec fsw;
  const DeviceSpec* FindDevice(const std::string& name) const;
};
// Everything read from the files (not the shared pointers, which are derived).
bool operator==(const SpacecraftSpec& a, const SpacecraftSpec& b);

// ---- Inter-spacecraft links ----
struct WindowSpec {
  double from_s = 0, to_s = 0;  // [from, to) of true time
  bool operator==(const WindowSpec&) const = default;
};
struct DelayBurstSpec {
  double from_s = 0, to_s = 0;  // [from, to) of true time of sending
  double extra_ms = 0;          // added to the delay of every message sent inside
  bool operator==(const DelayBurstSpec&) const = default;
};
struct GilbertElliottSpec {  // two-state burst loss; inert with the defaults
  double p_good_bad = 0;     // per message, good -> bad
  double p_bad_good = 1;     // per message, bad -> good
  double loss_good = 0;      // loss probability in the good state
  double loss_bad = 1;       // loss probability in the bad state
  bool operator==(const GilbertElliottSpec&) const = default;
};
struct IscLinkSpec {
  std::string from;                          // a spacecraft, or "all"
  std::string to;                            // a spacecraft, or "all" (every other one)
  double delay_ms = 0;                       // fixed delay
  double jitter_ms = 0;                      // 1 sigma, added to the delay (never before the send)
  bool light_time = false;                   // add range / c
  std::vector<WindowSpec> dropouts;          // no delivery inside
  std::vector<DelayBurstSpec> delay_bursts;  // extra delay inside (overlapping bursts add)
  double drop_probability = 0;               // independent loss per message
  GilbertElliottSpec gilbert_elliott;
  int max_bytes = 512;     // larger messages are refused (spacecraft::kMaxMessageBytes)
  double max_rate_hz = 0;  // messages per second above this are dropped; 0: unlimited
  // The radio's data rate (isc::LinkParams, fast/isc/link.h): bits per second, a whole number;
  // 0: unlimited (messages take no time on the air). With a rate, every message also carries
  // frame_overhead_bytes on the air, and the transmit queue holds queue_bytes (0: unbounded).
  double data_rate_bps = 0;
  int frame_overhead_bytes = 0;
  int queue_bytes = 0;
  bool Covers(const std::string& a, const std::string& b) const;
  bool operator==(const IscLinkSpec&) const = default;
};

// ---- Faults ----
struct FaultSpec {
  double at_s = 0;                // start (true time)
  std::optional<double> until_s;  // end; none: forever
  std::string spacecraft;         // a spacecraft's name
  std::string device;             // one of its devices
  devices::FaultKind kind = devices::FaultKind::kDropout;
  Vec3 value = Vec3::Zero();  // SI units of the output (a scalar fills value[0])
  double factor = 1.0;
  bool accelerometer = false;  // IMU: on the accelerometer triad (`triad: accelerometer`)
  int spacecraft_index = -1;   // resolved
  int device_index = -1;       // resolved: index in the spacecraft's devices
  devices::Fault ToFault() const;
  bool operator==(const FaultSpec&) const = default;
};

// ---- Telemetry ----
struct TelemetrySpec {
  int rate_divider = 10;             // a row per spacecraft every this many ticks (`rate_hz`, 100 Hz)
  int formation_rate_divider = 100;  // formation-error rows (`formation_rate_hz`, 10 Hz)
  bool operator==(const TelemetrySpec&) const = default;
};

// ---- Formation plan ----
// The geometry the formation flight software holds, and what the formation error is measured
// against: spacecraft i's reference (its root body's origin, inertial frame) at true time t is
// centre + Rz(theta(t)) slot_i(t). theta and the slots start at 0 and `slots`; each manoeuvre runs
// over [at_s, at_s + duration_s) with the profile s(tau) = (1 - cos(pi tau)) / 2: a rotation adds
// angle_deg * s to theta (about inertial +z), a reconfiguration moves every slot to its new value
// by s. Manoeuvres are in time order and do not overlap. The flight software gets the same plan on
// its command line (run layer).
struct ManoeuvreSpec {
  enum class Kind { kRotate, kReconfigure };
  Kind kind = Kind::kRotate;
  double at_s = 0, duration_s = 0;
  double angle_deg = 0;     // rotate
  std::vector<Vec3> slots;  // reconfigure: one per spacecraft, in spacecraft order
  bool operator==(const ManoeuvreSpec&) const = default;
};
struct FormationPlanSpec {
  bool present = false;  // the scenario has a `formation:` section
  int leader = 0;        // spacecraft index (`leader: NAME`)
  Vec3 centre_m = Vec3::Zero();
  double settling_s = 0;    // formation-error statistics from here
  std::vector<Vec3> slots;  // one per spacecraft, in spacecraft order (`slots: {NAME: [x, y, z]}`)
  std::vector<ManoeuvreSpec> manoeuvres;
  // The reference position of every spacecraft at true time t (seconds).
  std::vector<Vec3> Reference(double t) const;
  bool operator==(const FormationPlanSpec&) const = default;
};

// The longest simulated time a scenario may ask for (a duration, a time of day in it): simulated
// time counts nanoseconds in 64 bits (core::SimTime), about 292 years; a little is kept in hand so
// that sums of such times still fit.
inline constexpr double kMaxTimeSeconds = 9.0e9;

// ---- The scenario ----
struct FormationSpec {
  std::string name;
  std::string description;
  std::string file;       // the scenario file (absolute, normalised)
  double duration_s = 0;  // required; a whole number of ticks
  std::uint64_t seed = 1;
  EnvironmentSpec environment;
  TimingSpec timing;
  IntegratorSpec integrator;
  std::vector<SpacecraftSpec> spacecraft;
  std::vector<IscLinkSpec> isc;
  std::vector<FaultSpec> faults;
  TelemetrySpec telemetry;
  FormationPlanSpec formation;
  int FindSpacecraft(const std::string& name) const;  // index or -1
  bool operator==(const FormationSpec&) const;
};

// Reads a scenario and the vehicle files it names; every error of the files in one Error, one
// per line, "FILE:LINE:COL: key 'a.b': ...", and the same as data in Error::details: one Error
// per diagnostic with its file, line, column, key path (from the top of that file) and message.
// A file that cannot be read or parsed is one such diagnostic, its fields also set on the Error.
core::Result<FormationSpec> LoadScenario(const std::string& path);
// The same from text; `name` stands for the file (vehicle paths are relative to its directory).
core::Result<FormationSpec> ParseScenario(const std::string& text, const std::string& name);

// A YAML document of the spec with every default filled in (the seed included; vehicle files by
// absolute path; each spacecraft's devices with every parameter), which LoadScenario/ParseScenario
// reads back to an equal spec.
std::string WriteResolved(const FormationSpec& spec);

// Schedules the scenario's faults on one spacecraft's devices; `created` is what CreateDevices
// returned for that spacecraft's SpacecraftSpec::devices (the enabled ones, in order).
core::Status ScheduleFaults(const FormationSpec& spec, int spacecraft_index,
                            const std::vector<std::shared_ptr<devices::Device>>& created);

}  // namespace fast::scenario
