#include "fast/core/time.h"

#include <gtest/gtest.h>

namespace fast::core {
namespace {

TEST(SimTime, IntegerArithmeticDoesNotDrift) {
  SimTime t{};
  for (int i = 0; i < 1000000; ++i) t += kTick;
  EXPECT_EQ(t, SimTime::Seconds(1000));
  EXPECT_EQ(SimTime::FromSeconds(0.0015).ns, 1500000);
  EXPECT_EQ(SimTime::FromSeconds(-0.0015).ns, -1500000);
  EXPECT_DOUBLE_EQ(SimTime::Milliseconds(250).seconds(), 0.25);
}

}  // namespace
}  // namespace fast::core
