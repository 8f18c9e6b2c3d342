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
    if (mem_ == nullptr || n != n_) {
      if (auto s = Create(sys, t, x); !s.ok()) return s;
    } else if (&sys != sys_ || sys.input_epoch() != epoch_ || std::abs(t - t_last_) > 0.5e-9 ||
               std::memcmp(x.data(), x_last_.data(), sizeof(double) * n) != 0) {
      std::memcpy(N_VGetArrayPointer(y_), x.data(), sizeof(double) * n);
      sys_ = &sys;
      CVodeSetUserData(mem_, sys_);
      if (int f = CVodeReInit(mem_, t, y_); f < 0) return Fail("CVodeReInit", f);
      ++reinits_;
    }
    epoch_ = sys.input_epoch();
    double tret = t;
    const double tout = t + dt;
    const int flag = CVode(mem_, tout, y_, &tret, CV_NORMAL);
    if (flag < 0) {
      Free();  // the next call starts afresh
      return Fail("CVode", flag);
    }
    std::memcpy(x.data(), N_VGetArrayPointer(y_), sizeof(double) * n);
    x_last_ = x;
    t_last_ = tout;
    return {};
  }

  IntegratorStats stats() const override {
    IntegratorStats s;
    s.reinits = reinits_;
    s.steps = steps_done_;
    s.rhs_evals = rhs_done_;
    if (mem_ != nullptr) {
      long v = 0;
      CVodeGetNumSteps(mem_, &v);
      s.steps += v;
      CVodeGetNumRhsEvals(mem_, &v);
      s.rhs_evals += v;
    }
    return s;
  }

 private:
  static int Rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    static_cast<OdeSystem*>(user)->Derivative(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    return 0;
  }

  static core::Status Fail(const char* what, int flag) {
    return core::Error{fmt::format("cvode: {} failed: {}", what, CVodeGetReturnFlagName(flag))};
  }

  core::Status Create(OdeSystem& sys, double t, Eigen::Ref<Eigen::VectorXd> x) {
    Free();
    n_ = static_cast<int>(x.size());
    sys_ = &sys;
    y_ = N_VNew_Serial(n_, ctx_);
    std::memcpy(N_VGetArrayPointer(y_), x.data(), sizeof(double) * n_);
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
    x_last_.resize(n_);
    ++reinits_;
    return {};
  }

  void Free() {
    if (mem_ != nullptr) {
      long v = 0;
      CVodeGetNumSteps(mem_, &v);
      steps_done_ += v;
      CVodeGetNumRhsEvals(mem_, &v);
      rhs_done_ += v;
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
  Eigen::VectorXd x_last_;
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
