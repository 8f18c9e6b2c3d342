#include "fast/core/error.h"

#include <gtest/gtest.h>

namespace fast::core {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) return Error{"odd value " + std::to_string(x)};
  return x / 2;
}

TEST(Result, CarriesValueOrError) {
  auto a = Half(8);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(*a, 4);
  auto b = Half(7);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().message, "odd value 7");
}

TEST(CheckDeath, AbortsWithMessage) {
  EXPECT_DEATH(FAST_CHECK(1 + 1 == 3, "arithmetic broke"), "arithmetic broke");
}

}  // namespace
}  // namespace fast::core
