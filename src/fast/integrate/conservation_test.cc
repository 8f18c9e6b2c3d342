// Conservation laws on torque-free trees of every joint type, convergence orders, and CVODE's history.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fast/integrate/multibody_system.h"
#include "test_models.h"

namespace fast::integrate {
namespace {

using dynamics::Model;
using dynamics::State;

struct Invariants {
  double energy;
  dynamics::Vec6 momentum;
};

Invariants Measure(const MultibodySystem& sys) {
  const Model& m = sys.model();
  return {dynamics::KineticEnergy(m, sys.state(), sys.workspace()) +
              dynamics::PotentialEnergy(m, sys.state(), sys.workspace()),
          dynamics::Momentum(m, sys.state(), sys.workspace())};
}

Model TorqueFreeTree(std::uint32_t seed) {
  dynamics::testing::RandomTreeOptions o;
  o.bodies = 11;  // free root, then pin ... free (every type), then random; flexible bodies undamped
  auto r = dynamics::testing::RandomTree(seed, o).Compile();
  EXPECT_TRUE(r.ok());
  return std::move(r).value();
}

struct Drift {
  double energy_rel, momentum_rel;
};

Drift RunConservation(const Model& m, Integrator& integ, double seconds) {
  MultibodySystem sys(m);
  std::mt19937 rng(7);
  sys.SetState(dynamics::testing::RandomState(m, rng, 0.5));
  const Invariants i0 = Measure(sys);
  Drift d{0, 0};
  const int steps = static_cast<int>(seconds * 1000);
  for (int k = 1; k <= steps; ++k) {
    EXPECT_TRUE(sys.Advance(integ, core::kTick).ok());
    if (k % 100 == 0) {
      const Invariants i = Measure(sys);
      d.energy_rel = std::max(d.energy_rel, std::abs(i.energy - i0.energy) / std::abs(i0.energy));
      d.momentum_rel = std::max(d.momentum_rel, (i.momentum - i0.momentum).norm() / i0.momentum.norm());
    }
  }
  return d;
}

// Bounds are the drift measured here (printed) with a factor of about 3 of margin; see README.
TEST(Conservation, Rk4AtOneMillisecondOver100Seconds) {
  const Model m = TorqueFreeTree(21);
  auto integ = MakeIntegrator({.method = "rk4"});
  ASSERT_TRUE(integ.ok());
  const Drift d = RunConservation(m, **integ, 100.0);
  std::printf("rk4 1 ms, 100 s: energy %.3g, momentum %.3g (relative)\n", d.energy_rel, d.momentum_rel);
  EXPECT_LT(d.energy_rel, 5e-11);    // measured 1.6e-11
  EXPECT_LT(d.momentum_rel, 3e-10);  // measured 9.5e-11
}

TEST(Conservation, CvodeAtRtol1e12Over100Seconds) {
  const Model m = TorqueFreeTree(21);
  IntegratorOptions o;
  o.method = "cvode";
  o.rtol = 1e-12;
  o.atol = 1e-14;
  auto integ = MakeIntegrator(o);
  ASSERT_TRUE(integ.ok());
  const Drift d = RunConservation(m, **integ, 100.0);
  std::printf("cvode rtol 1e-12, 100 s: energy %.3g, momentum %.3g (relative)\n", d.energy_rel,
              d.momentum_rel);
  EXPECT_LT(d.energy_rel, 1e-9);            // measured 3.1e-10
  EXPECT_LT(d.momentum_rel, 3e-10);         // measured 4.6e-11
  EXPECT_EQ((*integ)->stats().reinits, 1);  // one start, no restart: inputs never changed
}

// Error at t = 1 s against a fine reference, for three step sizes halving.
double FinalError(const Model& m, const std::string& method, double h, const Eigen::VectorXd& ref) {
  MultibodySystem sys(m);
  std::mt19937 rng(4);
  sys.SetState(dynamics::testing::RandomState(m, rng, 1.0));
  auto integ = MakeIntegrator({.method = method});
  const core::SimTime dt = core::SimTime::FromSeconds(h);
  const int n = static_cast<int>(std::lround(1.0 / h));
  for (int k = 0; k < n; ++k) EXPECT_TRUE(sys.Advance(**integ, dt).ok());
  if (ref.size() == 0) return 0;
  return (sys.x() - ref).cwiseAbs().maxCoeff();
}

Eigen::VectorXd Reference(const Model& m) {
  MultibodySystem sys(m);
  std::mt19937 rng(4);
  sys.SetState(dynamics::testing::RandomState(m, rng, 1.0));
  auto integ = MakeIntegrator({.method = "rk4"});
  for (int k = 0; k < 20000; ++k) EXPECT_TRUE(sys.Advance(**integ, core::SimTime::Microseconds(50)).ok());
  return sys.x();
}

TEST(Convergence, EulerIsFirstOrderAndRk4FourthOrder) {
  dynamics::testing::RandomTreeOptions o;
  o.bodies = 6;
  auto r = dynamics::testing::RandomTree(3, o).Compile();
  ASSERT_TRUE(r.ok());
  const Model& m = *r;
  const Eigen::VectorXd ref = Reference(m);
  auto slope = [&](const std::string& method, double h0) {
    const double e1 = FinalError(m, method, h0, ref), e2 = FinalError(m, method, h0 / 2, ref),
                 e3 = FinalError(m, method, h0 / 4, ref);
    std::printf("%s: errors %.3g %.3g %.3g\n", method.c_str(), e1, e2, e3);
    return 0.5 * (std::log2(e1 / e2) + std::log2(e2 / e3));
  };
  const double se = slope("euler", 2e-3);
  // RK4 from 2.5 ms: its asymptotic range on this tree (at 40 ms the modes are resolved coarsely).
  const double sr = slope("rk4", 2.5e-3);
  std::printf("slopes: euler %.3f, rk4 %.3f\n", se, sr);
  EXPECT_NEAR(se, 1.0, 0.2);
  EXPECT_NEAR(sr, 4.0, 0.2);
}

TEST(Cvode, KeepsHistoryAndRestartsOnlyWhereInputsChange) {
  const Model m = TorqueFreeTree(5);
  MultibodySystem sys(m);
  std::mt19937 rng(2);
  sys.SetState(dynamics::testing::RandomState(m, rng, 0.3));
  IntegratorOptions o;
  o.method = "cvode";
  o.rtol = 1e-8;
  o.atol = 1e-10;
  auto integ = MakeIntegrator(o);
  ASSERT_TRUE(integ.ok());
  Integrator& cv = **integ;
  for (int k = 0; k < 2000; ++k) ASSERT_TRUE(sys.Advance(cv, core::kTick).ok());
  EXPECT_EQ(cv.stats().reinits, 1);
  EXPECT_LT(cv.stats().steps, 1000);  // internal steps are longer than the 1 ms calls
  // Same inputs again: no restart. A changed input: exactly one.
  sys.SetInputs(sys.inputs());
  ASSERT_TRUE(sys.Advance(cv, core::kTick).ok());
  EXPECT_EQ(cv.stats().reinits, 1);
  dynamics::Loads l = sys.inputs();
  l.tau[0] = 0.5;
  sys.SetInputs(l);
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(sys.Advance(cv, core::kTick).ok());
  EXPECT_EQ(cv.stats().reinits, 2);
  // Variable dt per call, and an edit of the state by the caller restarts too.
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(sys.Advance(cv, core::SimTime::Microseconds(900 + 37 * k)).ok());
  EXPECT_EQ(cv.stats().reinits, 2);
  State s = sys.state();
  s.u[0] += 0.1;
  sys.SetState(s);
  ASSERT_TRUE(sys.Advance(cv, core::kTick).ok());
  EXPECT_EQ(cv.stats().reinits, 3);
  // Quaternions reported unit norm.
  EXPECT_NEAR(sys.state().q.head<4>().norm(), 1.0, 1e-15);
}

TEST(Integrators, UnknownNamesAreRefused) {
  EXPECT_EQ(MakeIntegrator({.method = "rk45"}).error().message,
            "unknown integrator 'rk45' (expected euler, rk4 or cvode)");
  IntegratorOptions o;
  o.method = "cvode";
  o.cvode_method = "radau";
  EXPECT_EQ(MakeIntegrator(o).error().message,
            "integrator 'cvode': unknown method 'radau' (expected adams or bdf)");
}

}  // namespace
}  // namespace fast::integrate
