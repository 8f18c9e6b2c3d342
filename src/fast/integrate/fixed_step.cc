// Explicit Euler and classic fourth-order Runge-Kutta.
#include <cmath>

#include "fast/integrate/integrator.h"
#include "fast/integrate/integrators_impl.h"

namespace fast::integrate {
namespace {

IntegratorState FixedStepState(const char* method, const IntegratorStats& stats) {
  IntegratorState s;
  s.method = method;
  s.stats = stats;
  return s;
}

core::Status SetFixedStepState(const char* method, const IntegratorState& s, IntegratorStats& stats) {
  if (auto st = CheckMethod(method, s); !st.ok()) return st;
  stats = s.stats;
  return {};
}

int Substeps(double dt, double max_step) {
  return max_step > 0 ? std::max(1, static_cast<int>(std::ceil(dt / max_step - 1e-12))) : 1;
}

class Euler final : public Integrator {
 public:
  explicit Euler(double max_step) : max_step_(max_step) {}
  const char* name() const override { return "euler"; }
  core::Status Advance(OdeSystem& sys, double t, double dt, Eigen::Ref<Eigen::VectorXd> x) override {
    if (k_.size() != x.size()) k_.resize(x.size());
    const int n = Substeps(dt, max_step_);
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
      sys.Derivative(t + i * h, x.data(), k_.data());
      x += h * k_;
      sys.Project(x.data());
    }
    stats_.steps += n;
    stats_.rhs_evals += n;
    return {};
  }
  IntegratorStats stats() const override { return stats_; }
  // The stats are all it keeps (k_ is scratch).
  IntegratorState state() const override { return FixedStepState(name(), stats_); }
  core::Status CheckState(const IntegratorState& s) const override { return CheckMethod(name(), s); }
  core::Status set_state(const IntegratorState& s) override { return SetFixedStepState(name(), s, stats_); }

 private:
  double max_step_;
  Eigen::VectorXd k_;
  IntegratorStats stats_;
};

class Rk4 final : public Integrator {
 public:
  explicit Rk4(double max_step) : max_step_(max_step) {}
  const char* name() const override { return "rk4"; }
  core::Status Advance(OdeSystem& sys, double t, double dt, Eigen::Ref<Eigen::VectorXd> x) override {
    if (k1_.size() != x.size()) {
      for (auto* v : {&k1_, &k2_, &k3_, &k4_, &tmp_}) v->resize(x.size());
    }
    const int n = Substeps(dt, max_step_);
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
      const double t0 = t + i * h;
      sys.Derivative(t0, x.data(), k1_.data());
      tmp_ = x + 0.5 * h * k1_;
      sys.Derivative(t0 + 0.5 * h, tmp_.data(), k2_.data());
      tmp_ = x + 0.5 * h * k2_;
      sys.Derivative(t0 + 0.5 * h, tmp_.data(), k3_.data());
      tmp_ = x + h * k3_;
      sys.Derivative(t0 + h, tmp_.data(), k4_.data());
      x += (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
      sys.Project(x.data());
    }
    stats_.steps += n;
    stats_.rhs_evals += 4L * n;
    return {};
  }
  IntegratorStats stats() const override { return stats_; }
  // The stats are all it keeps (the stages are scratch).
  IntegratorState state() const override { return FixedStepState(name(), stats_); }
  core::Status CheckState(const IntegratorState& s) const override { return CheckMethod(name(), s); }
  core::Status set_state(const IntegratorState& s) override { return SetFixedStepState(name(), s, stats_); }

 private:
  double max_step_;
  Eigen::VectorXd k1_, k2_, k3_, k4_, tmp_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Integrator> MakeEuler(double max_step) {
  return std::make_unique<Euler>(max_step);
}
std::unique_ptr<Integrator> MakeRk4(double max_step) {
  return std::make_unique<Rk4>(max_step);
}

}  // namespace fast::integrate
