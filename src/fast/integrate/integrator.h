// Numerical integrators chosen per run by name: "euler", "rk4" and "cvode" (SUNDIALS CVODE, Adams or
// BDF). Each advances an OdeSystem by a caller-given dt that may differ on every call.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"

namespace fast::integrate {

// dx/dt = f(t, x). Derivative must not throw or allocate.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual int size() const = 0;
  virtual void Derivative(double t, const double* x, double* xdot) = 0;
  // Brings x back onto its manifold (unit quaternions) after a fixed step.
  virtual void Project(double* x) { (void)x; }
  // Changes whenever an input changes discontinuously; adaptive integrators restart there.
  virtual std::uint64_t input_epoch() const { return 0; }
};

struct IntegratorOptions {
  std::string method = "rk4";          // euler | rk4 | cvode
  double max_step = 0.0;               // euler/rk4: split a call into steps no longer than this (0: one step)
  std::string cvode_method = "adams";  // adams (non-stiff, fixed point) | bdf (stiff, Newton, dense)
  double rtol = 1e-10;
  double atol = 1e-12;
  long max_internal_steps = 1000000;  // cvode: per call
};

struct IntegratorStats {
  long steps = 0;      // internal steps taken
  long rhs_evals = 0;  // derivative evaluations
  long reinits = 0;    // cvode restarts (first start included)
};

// What CVODE keeps since its last start, as the record a replay rebuilds it from (cvode.cc: its
// history cannot be set through its API).
struct CvodeHistory {
  std::uint64_t epoch = 0;  // the system's input epoch over it
  double t_last = 0;        // where the last call ended, and the state there
  std::vector<double> x_last;
  double start_t = 0, start_tout = 0;  // the last start and its first tout
  std::vector<double> start_x;
  long steps = 0, rhs_evals = 0;  // CVODE's counts since the start
};

// The mutable state of an integrator, plain data. Euler and RK4 keep only their stats (their stages
// are scratch); CVODE its counts and, once started, its history.
struct IntegratorState {
  std::string method;        // Integrator::name() of the integrator it is of
  IntegratorStats stats;     // euler, rk4: stats(); cvode: reinits and the counts before the last start
  bool has_history = false;  // cvode: started (or restored and not yet replayed)
  CvodeHistory history;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual const char* name() const = 0;
  // Advances x from time t by dt > 0 seconds.
  virtual core::Status Advance(OdeSystem& sys, double t, double dt, Eigen::Ref<Eigen::VectorXd> x) = 0;
  virtual IntegratorStats stats() const = 0;
  // What the integrator keeps between calls (a copy), and setting it into an integrator made with
  // the same options: the next Advance, on the restored system at the saved time and state, gives
  // bit for bit what the source's next Advance would have given (CVODE replays its history there).
  // Refused, changing nothing, for another method or an inconsistent history.
  virtual IntegratorState state() const = 0;
  // Whether set_state would take `s`.
  virtual core::Status CheckState(const IntegratorState& s) const = 0;
  virtual core::Status set_state(const IntegratorState& s) = 0;
  // Checkpoints of state(): a tag of the method ("EULR", "RK4", "CVOD") and its members. Load reads
  // into an integrator made with the same options; a state set_state refuses fails the reader.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);
};

// Refuses an unknown method or bad tolerance with an error naming it.
core::Result<std::unique_ptr<Integrator>> MakeIntegrator(const IntegratorOptions& options);

}  // namespace fast::integrate
