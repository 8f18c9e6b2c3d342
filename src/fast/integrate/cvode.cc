// SUNDIALS CVODE behind the Integrator interface. CVODE keeps its history across calls and is
// restarted (CVodeReInit) only where something really changed: the system's input epoch, the time,
// or the state handed in (an edit by the caller). Outputs between its internal steps come from
// CVODE's own interpolation (CV_NORMAL), so a 1 ms call rate does not force 1 ms steps.
#include <cvode/cvode.h>
#include <fmt/format.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

#include "fast/integrate/integrators_impl.h"

namespace fast::integrate {
namespace {

class Cvode final : public Integrator {
 public:
  explicit Cvode(const IntegratorOptions& o) : opt_(o), bdf_(o.cvode_method == "bdf") {
    FAST_CHECK(SUNContext_Create(nullptr, &ctx_) == 0, "SUNContext_Create failed");
  }
  ~Cvode() override {
    Free();
    SUNContext_Free(&ctx_);
  }
  Cvode(const Cvode&) = delete;
  Cvode& operator=(const Cvode&) = delete;

  const char* name() const override { return "cvode"; }

  core::Status Advance(OdeSystem& sys, double t, double dt, Eigen::Ref<Eigen::VectorXd> x) override {
    const int n = static_cast<int>(x.size());
    if (pending_) {
      if (auto s = Resume(sys, t, x); !s.ok()) return s;
    }
    const double tout = t + dt;
    if (mem_ == nullptr || n != n_) {
      if (auto s = Create(sys, t, x.data(), n); !s.ok()) return s;
      ++reinits_;
      Record(t, x.data(), tout);
    } else if (&sys != sys_ || sys.input_epoch() != epoch_ || Restarts(t, x)) {
      Harvest();  // CVodeReInit zeroes CVODE's counters
      std::memcpy(N_VGetArrayPointer(y_), x.data(), sizeof(double) * n);
      sys_ = &sys;
      CVodeSetUserData(mem_, sys_);
      if (int f = CVodeReInit(mem_, t, y_); f < 0) return Fail("CVodeReInit", f);
      ++reinits_;
      Record(t, x.data(), tout);
    }
    epoch_ = sys.input_epoch();
    double tret = t;
    const int flag = CVode(mem_, tout, y_, &tret, CV_NORMAL);
    if (flag < 0) {
      Free();  // the next call starts afresh
      return Fail("CVode", flag);
    }
    std::memcpy(x.data(), N_VGetArrayPointer(y_), sizeof(double) * n);
    std::memcpy(x_last_.data(), x.data(), sizeof(double) * n);
    t_last_ = tout;
    return {};
  }

  IntegratorStats stats() const override {
    IntegratorStats s;
    s.reinits = reinits_;
    s.steps = steps_done_;
    s.rhs_evals = rhs_done_;
    const auto [steps, rhs] = Current();
    s.steps += steps;
    s.rhs_evals += rhs;
    return s;
  }

  // CVODE's history (Nordsieck array, step, order, error weights, Jacobian) cannot be set through
  // its API, so a checkpoint records how it was made instead: after a start ((Re)Init) at (t0, x0)
  // the internal steps depend only on t0, x0, the right-hand side (whose inputs are constant until
  // the epoch changes, which restarts) and the first tout (the initial step estimate uses it);
  // later touts only choose where to interpolate. set_state keeps that record and the next Advance
  // replays it on the restored system: a start at (t0, x0), CVode to the first tout, CVode to the
  // last tout, which leaves CVODE as the saved integrator was. The replay integrates again
  // everything since the last start (as long as that stretch of the run took to integrate).
  IntegratorState state() const override {
    IntegratorState s;
    s.method = name();
    s.stats.reinits = reinits_;
    s.stats.steps = steps_done_;
    s.stats.rhs_evals = rhs_done_;
    s.has_history = mem_ != nullptr || pending_;
    if (!s.has_history) return s;
    const auto [steps, rhs] = Current();
    s.history = {epoch_, t_last_, x_last_, start_t_, start_tout_, start_x_, steps, rhs};
    return s;
  }

  core::Status CheckState(const IntegratorState& s) const override {
    if (auto st = CheckMethod(name(), s); !st.ok()) return st;
    const CvodeHistory& h = s.history;
    if (s.has_history && (h.x_last.empty() || h.start_x.size() != h.x_last.size()))
      return core::Error{
          fmt::format("cvode: a history of {} states started from {}", h.x_last.size(), h.start_x.size())};
    if (s.has_history && !(h.start_tout > h.start_t && h.t_last >= h.start_tout))
      return core::Error{fmt::format("cvode: a history started at {} s, first to {} s, last to {} s",
                                     h.start_t, h.start_tout, h.t_last)};
    return {};
  }

  core::Status set_state(const IntegratorState& s) override {
    if (auto st = CheckState(s); !st.ok()) return st;
    const CvodeHistory& h = s.history;
    Free();
    pending_ = false;
    reinits_ = s.stats.reinits;
    steps_done_ = s.stats.steps;
    rhs_done_ = s.stats.rhs_evals;
    if (!s.has_history) return {};
    epoch_ = h.epoch;
    t_last_ = h.t_last;
    x_last_ = h.x_last;
    start_t_ = h.start_t;
    start_x_ = h.start_x;
    start_tout_ = h.start_tout;
    pending_steps_ = h.steps;
    pending_rhs_ = h.rhs_evals;
    n_ = static_cast<int>(x_last_.size());
    pending_ = true;
    return {};
  }

 private:
  static int Rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    static_cast<OdeSystem*>(user)->Derivative(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    return 0;
  }

  static core::Status Fail(const char* what, int flag) {
    return core::Error{fmt::format("cvode: {} failed: {}", what, CVodeGetReturnFlagName(flag))};
  }

  // Whether a call at (t, x) must restart: the time or the state is not where the last call ended
  // (the caller edited them).
  bool Restarts(double t, const Eigen::Ref<Eigen::VectorXd>& x) const {
    return std::abs(t - t_last_) > 0.5e-9 || std::memcmp(x.data(), x_last_.data(), sizeof(double) * n_) != 0;
  }

  // CVODE's own counts since its last start.
  std::pair<long, long> Current() const {
    if (pending_) return {pending_steps_, pending_rhs_};
    long steps = 0, rhs = 0;
    if (mem_ != nullptr) {
      CVodeGetNumSteps(mem_, &steps);
      CVodeGetNumRhsEvals(mem_, &rhs);
    }
    return {steps, rhs};
  }

  // Adds CVODE's counts since its last start to the totals (before a restart or a free).
  void Harvest() {
    const auto [steps, rhs] = Current();
    steps_done_ += steps;
    rhs_done_ += rhs;
  }

  void Record(double t0, const double* x0, double tout) {
    start_t_ = t0;
    std::memcpy(start_x_.data(), x0, sizeof(double) * n_);
    start_tout_ = tout;
  }

  // The first Advance after Load: replays the saved history (see Save), or, where the saved
  // integrator would have restarted anyway, starts afresh as it would have.
  core::Status Resume(OdeSystem& sys, double t, const Eigen::Ref<Eigen::VectorXd>& x) {
    pending_ = false;
    if (static_cast<int>(x.size()) != n_ || sys.input_epoch() != epoch_ || Restarts(t, x)) {
      steps_done_ += pending_steps_;
      rhs_done_ += pending_rhs_;
      return {};  // mem_ is null: Advance starts here and counts it
    }
    if (auto s = Create(sys, start_t_, start_x_.data(), n_); !s.ok()) return s;
    // The saved calls each stayed under the step limit; the replay makes them in one or two calls.
    CVodeSetMaxNumSteps(mem_, -1);
    double tret = start_t_;
    int flag = CVode(mem_, start_tout_, y_, &tret, CV_NORMAL);
    if (flag >= 0 && t_last_ != start_tout_) flag = CVode(mem_, t_last_, y_, &tret, CV_NORMAL);
    if (flag < 0) {
      Free();
      return Fail("CVode (replay of the restored history)", flag);
    }
    CVodeSetMaxNumSteps(mem_, opt_.max_internal_steps);
    const auto [steps, rhs] = Current();
    const bool same_state = std::memcmp(N_VGetArrayPointer(y_), x_last_.data(), sizeof(double) * n_) == 0;
    if (steps != pending_steps_ || rhs != pending_rhs_ || !same_state) {
      Free();
      return core::Error{fmt::format(
          "cvode: the replay of the restored history gave {} steps and {} evaluations{} where the "
          "saved run took {} and {}",
          steps, rhs, same_state ? "" : " and another state", pending_steps_, pending_rhs_)};
    }
    return {};
  }

  // A new CVODE memory at (t, x0) (CVodeInit) with the options' settings.
  core::Status Create(OdeSystem& sys, double t, const double* x0, int n) {
    Free();
    n_ = n;
    sys_ = &sys;
    y_ = N_VNew_Serial(n_, ctx_);
    std::memcpy(N_VGetArrayPointer(y_), x0, sizeof(double) * n_);
    mem_ = CVodeCreate(bdf_ ? CV_BDF : CV_ADAMS, ctx_);
    if (int f = CVodeInit(mem_, Rhs, t, y_); f < 0) return Fail("CVodeInit", f);
    CVodeSetUserData(mem_, sys_);
    CVodeSStolerances(mem_, opt_.rtol, opt_.atol);
    CVodeSetMaxNumSteps(mem_, opt_.max_internal_steps);
    if (bdf_) {
      A_ = SUNDenseMatrix(n_, n_, ctx_);
      ls_ = SUNLinSol_Dense(y_, A_, ctx_);
      if (int f = CVodeSetLinearSolver(mem_, ls_, A_); f < 0) return Fail("CVodeSetLinearSolver", f);
    } else {
      nls_ = SUNNonlinSol_FixedPoint(y_, 0, ctx_);
      if (int f = CVodeSetNonlinearSolver(mem_, nls_); f < 0) return Fail("CVodeSetNonlinearSolver", f);
    }
    x_last_.resize(static_cast<std::size_t>(n_));
    start_x_.resize(static_cast<std::size_t>(n_));
    return {};
  }

  void Free() {
    if (mem_ != nullptr) {
      Harvest();
      CVodeFree(&mem_);
    }
    if (nls_ != nullptr) SUNNonlinSolFree(nls_);
    if (ls_ != nullptr) SUNLinSolFree(ls_);
    if (A_ != nullptr) SUNMatDestroy(A_);
    if (y_ != nullptr) N_VDestroy(y_);
    mem_ = nullptr;
    nls_ = nullptr;
    ls_ = nullptr;
    A_ = nullptr;
    y_ = nullptr;
  }

  IntegratorOptions opt_;
  bool bdf_;
  SUNContext ctx_ = nullptr;
  void* mem_ = nullptr;
  N_Vector y_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver ls_ = nullptr;
  SUNNonlinearSolver nls_ = nullptr;
  OdeSystem* sys_ = nullptr;
  int n_ = 0;
  std::uint64_t epoch_ = 0;
  double t_last_ = 0;
  std::vector<double> x_last_;
  // The last start: its time, state and first tout (what a replay needs).
  double start_t_ = 0, start_tout_ = 0;
  std::vector<double> start_x_;
  // Loaded, not replayed yet (the next Advance does), with CVODE's counts since the start.
  bool pending_ = false;
  long pending_steps_ = 0, pending_rhs_ = 0;
  long reinits_ = 0, steps_done_ = 0, rhs_done_ = 0;
};

}  // namespace

core::Result<std::unique_ptr<Integrator>> MakeCvode(const IntegratorOptions& o) {
  if (o.cvode_method != "adams" && o.cvode_method != "bdf") {
    return core::Error{
        fmt::format("integrator 'cvode': unknown method '{}' (expected adams or bdf)", o.cvode_method)};
  }
  return std::unique_ptr<Integrator>(std::make_unique<Cvode>(o));
}

core::Result<std::unique_ptr<Integrator>> MakeIntegrator(const IntegratorOptions& o) {
  if (!(o.max_step >= 0))
    return core::Error{fmt::format("integrator: max_step must be >= 0 (got {})", o.max_step)};
  if (o.method == "euler") return MakeEuler(o.max_step);
  if (o.method == "rk4") return MakeRk4(o.max_step);
  if (o.method == "cvode") {
    if (!(o.rtol > 0) || !(o.atol > 0)) {
      return core::Error{
          fmt::format("integrator 'cvode': rtol and atol must be positive (got {}, {})", o.rtol, o.atol)};
    }
    return MakeCvode(o);
  }
  return core::Error{fmt::format("unknown integrator '{}' (expected euler, rk4 or cvode)", o.method)};
}

}  // namespace fast::integrate
