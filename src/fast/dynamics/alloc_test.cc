// The step loop allocates nothing: ForwardDynamics (and inverse dynamics) on a tree with flexible
// bodies, counted with a global operator new.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "fast/dynamics/test_models.h"

namespace {
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
  ++g_allocs;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace fast::dynamics {
namespace {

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
  const long before = g_allocs.load();
  for (int i = 0; i < 10; ++i) {
    ForwardDynamics(*m, s, l, ws);
    InverseDynamics(*m, s, l, udot, ws);
    (void)KineticEnergy(*m, s, ws);
  }
  EXPECT_EQ(g_allocs.load() - before, 0);
}

}  // namespace
}  // namespace fast::dynamics
