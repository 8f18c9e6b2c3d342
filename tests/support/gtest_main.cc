// The main of every GoogleTest executable registered by fast_test (cmake/FastTargets.cmake).
// CTest runs one test per process and reads the output and the exit status:
//   - a test whose suite's SetUpTestSuite (or a global environment's SetUp) failed is failed here
//     before its body runs. GoogleTest reports such a failure apart from the tests, whose own
//     result stays "skipped" when they GTEST_SKIP on the missing fixture, and ctest takes a
//     "[  SKIPPED ]" line in the output (gtest_discover_tests' SKIP_REGULAR_EXPRESSION) as a skip
//     whatever the exit status: a broken fixture passed as skipped;
//   - exit 1 on any failure, 77 (SKIP_RETURN_CODE) when every selected test skipped, else 0.
#include <gtest/gtest.h>

#include <cstdio>

namespace {

class FixtureFailuresFailTests : public testing::EmptyTestEventListener {
  void OnTestStart(const testing::TestInfo& test) override {
    const testing::UnitTest& u = *testing::UnitTest::GetInstance();
    const testing::TestSuite* suite = u.current_test_suite();
    if (u.ad_hoc_test_result().Failed()) {
      ADD_FAILURE() << "a global test environment's SetUp failed (see above): " << test.name()
                    << " cannot pass";
    } else if (suite != nullptr && suite->ad_hoc_test_result().Failed()) {
      ADD_FAILURE() << suite->name() << "'s SetUpTestSuite failed (see above): " << test.name()
                    << " cannot pass";
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  // Appended after the default printer: it sees the test start first, and the failure added here
  // is the test's own.
  testing::UnitTest::GetInstance()->listeners().Append(new FixtureFailuresFailTests);
  const int rc = RUN_ALL_TESTS();
  const testing::UnitTest& u = *testing::UnitTest::GetInstance();
  if (rc != 0 || u.Failed()) return 1;
  if (u.test_to_run_count() > 0 && u.skipped_test_count() == u.test_to_run_count()) {
    std::printf("every selected test skipped (%d), none failed: exit status 77\n", u.skipped_test_count());
    return 77;
  }
  return 0;
}
