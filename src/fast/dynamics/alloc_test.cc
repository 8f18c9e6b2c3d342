// The step loop allocates nothing: ForwardDynamics (and inverse dynamics) on a tree with flexible
// bodies, counted with a global operator new.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "test_models.h"

namespace fast::dynamics {
namespace {

TEST(Allocation, CounterSeesAnAllocation) {
  const long before = core::testing::AllocationCount();
  int* volatile p = new int(1);
  delete p;
  EXPECT_EQ(core::testing::AllocationCount() - before, 1);
}

TEST(Allocation, ForwardAndInverseDynamicsAllocateNothing) {
  testing::RandomTreeOptions o;
  o.bodies = 20;
  auto m = testing::RandomTree(11, o).Compile();
  ASSERT_TRUE(m.ok());
  std::mt19937 rng(1);
  const State s = testing::RandomState(*m, rng);
  const Loads l = testing::RandomLoads(*m, rng);
  Workspace ws(*m);
  const Eigen::VectorXd udot = Eigen::VectorXd::Ones(m->nu());
  const long before = core::testing::AllocationCount();
  for (int i = 0; i < 10; ++i) {
    ForwardDynamics(*m, s, l, ws);
    InverseDynamics(*m, s, l, udot, ws);
    (void)KineticEnergy(*m, s, ws);
  }
  EXPECT_EQ(core::testing::AllocationCount() - before, 0);
}

}  // namespace
}  // namespace fast::dynamics
