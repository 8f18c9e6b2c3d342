// Numerical integrators chosen per run by name: "euler", "rk4" and "cvode" (SUNDIALS CVODE, Adams or
// BDF). Each advances an OdeSystem by a caller-given dt that may differ on every call.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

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

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual const char* name() const = 0;
  // Advances x from time t by dt > 0 seconds.
  virtual core::Status Advance(OdeSystem& sys, double t, double dt, Eigen::Ref<Eigen::VectorXd> x) = 0;
  virtual IntegratorStats stats() const = 0;
  // Checkpoints: what the integrator keeps between calls (its stats; CVODE the record of its
  // history since its last start). Load reads into an integrator made with the same options; the
  // next Advance, on the restored system at the saved time and state, gives bit for bit what the
  // saved integrator's next Advance would have given.
  virtual void Save(core::StateWriter& w) const = 0;
  virtual void Load(core::StateReader& r) = 0;
};

// Refuses an unknown method or bad tolerance with an error naming it.
core::Result<std::unique_ptr<Integrator>> MakeIntegrator(const IntegratorOptions& options);

}  // namespace fast::integrate
