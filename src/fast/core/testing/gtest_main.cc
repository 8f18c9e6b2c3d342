// The main of every GoogleTest executable registered by fast_test (cmake/FastTargets.cmake).
// CTest runs one test per process; the exit status is what it reads:
//   1   anything failed, a failure in SetUpTestSuite/TearDownTestSuite or an environment included
//       (GoogleTest reports those apart from the tests, whose own result may still be "skipped");
//   77  every selected test was skipped and nothing failed (ctest: SKIP_RETURN_CODE 77);
//   0   otherwise.
// GoogleTest's own main returns 0 for a skip, and gtest_discover_tests' default marks a test as
// skipped on "[  SKIPPED ]" in its output whatever else failed; this main makes both honest.
#include <cstdio>

#include <gtest/gtest.h>

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  const testing::UnitTest& u = *testing::UnitTest::GetInstance();
  if (rc != 0 || u.Failed()) return 1;
  if (u.test_to_run_count() > 0 && u.skipped_test_count() == u.test_to_run_count()) {
    std::printf("FAST_TEST_SKIPPED: %d of %d selected tests skipped, none failed\n", u.skipped_test_count(),
                u.test_to_run_count());
    return 77;
  }
  return 0;
}
