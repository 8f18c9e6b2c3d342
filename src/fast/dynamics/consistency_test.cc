// Forward dynamics (ABA), inverse dynamics (RNEA) and the mass matrix agree on random trees of every
// joint type, flexible bodies included.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "test_models.h"

namespace fast::dynamics {
namespace {

double RelErr(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

class RandomTrees : public ::testing::TestWithParam<int> {};

TEST_P(RandomTrees, AbaRneaAndMassMatrixAgree) {
  const int n = GetParam();
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    testing::RandomTreeOptions o;
    o.bodies = n;
    o.free_root = seed % 3 != 0;
    auto model = testing::RandomTree(seed * 977 + n, o).Compile();
    ASSERT_TRUE(model.ok()) << model.error().message;
    const Model& m = *model;
    std::mt19937 rng(seed);
    const State s = testing::RandomState(m, rng);
    const Loads loads = testing::RandomLoads(m, rng);
    Workspace ws(m);

    ForwardDynamics(m, s, loads, ws);
    const Eigen::VectorXd udot = ws.udot;
    ASSERT_TRUE(udot.allFinite());

    // Inverse dynamics of the ABA result returns the applied generalised forces.
    InverseDynamics(m, s, loads, udot, ws);
    EXPECT_LT(RelErr(ws.tau, loads.tau), 1e-10) << "n=" << n << " seed=" << seed;

    // M udot + bias = tau, and solving with M gives the ABA accelerations.
    Loads no_tau = loads;
    no_tau.tau.setZero();
    InverseDynamics(m, s, no_tau, Eigen::VectorXd::Zero(m.nu()), ws);
    const Eigen::VectorXd bias = ws.tau;
    const Eigen::MatrixXd M = MassMatrix(m, s, ws);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M).eigenvalues().minCoeff(), 0.0);
    const Eigen::VectorXd x = M.ldlt().solve(loads.tau - bias);
    EXPECT_LT(RelErr(x, udot), 1e-10) << "n=" << n << " seed=" << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, RandomTrees, ::testing::Values(1, 2, 3, 5, 9, 16, 25, 40));

TEST(Prescribed, JointFollowsGivenAccelerationAndReportsItsForce) {
  testing::RandomTreeOptions o;
  o.bodies = 7;
  auto free_model = testing::RandomTree(5, o).Compile();
  o.prescribed_body = 2;
  auto presc_model = testing::RandomTree(5, o).Compile();
  ASSERT_TRUE(free_model.ok() && presc_model.ok());
  const Model& fm = *free_model;
  const Model& pm = *presc_model;
  ASSERT_TRUE(pm.body(pm.FindBody("b2")).prescribed);
  std::mt19937 rng(3);
  const State s = testing::RandomState(fm, rng);
  const Loads loads = testing::RandomLoads(fm, rng);
  Workspace ws(fm), wp(pm);
  ForwardDynamics(fm, s, loads, ws);
  // Prescribing b2 to the accelerations it had when free gives the same motion, and the joint force
  // reported for it is the one that was applied.
  const Body& b = pm.body(pm.FindBody("b2"));
  Loads pl = loads;
  for (int j = 0; j < b.nu_joint; ++j) {
    pl.udot_prescribed[b.u_index + j] = ws.udot[b.u_index + j];
    pl.tau[b.u_index + j] = 0.0;  // ignored for a prescribed joint
  }
  ForwardDynamics(pm, s, pl, wp);
  EXPECT_LT(RelErr(wp.udot, ws.udot), 1e-10);
  for (int j = 0; j < b.nu_joint; ++j) {
    EXPECT_NEAR(wp.tau[b.u_index + j], loads.tau[b.u_index + j], 1e-10);
  }
}

}  // namespace
}  // namespace fast::dynamics
