#include "fast/spacecraft/worker_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace fast::spacecraft {
namespace {

// Runs n indices and returns how many times each was called.
std::vector<int> Calls(WorkerPool& pool, int n, core::Status* result = nullptr) {
  std::vector<std::atomic<int>> calls(static_cast<std::size_t>(n));
  auto s = pool.Run(n, [&](int i) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, n);
    if (i >= 0 && i < n) ++calls[static_cast<std::size_t>(i)];
    return core::Status{};
  });
  if (result) *result = s;
  std::vector<int> out;
  for (auto& c : calls) out.push_back(c.load());
  return out;
}

TEST(WorkerPool, CallsEveryIndexExactlyOnceOnAnyNumberOfThreads) {
  for (int threads = 1; threads <= 4; ++threads) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    // The same pool again and again (its helpers wait between runs), n up and down.
    for (int round = 0; round < 3; ++round)
      for (int n : {0, 1, 7, 100, 7, 1}) {
        core::Status s = core::Error{"not run"};
        const auto calls = Calls(pool, n, &s);
        EXPECT_TRUE(s.ok()) << s.message();
        EXPECT_EQ(calls, std::vector<int>(static_cast<std::size_t>(n), 1))
            << threads << " threads, n = " << n << ", round " << round;
      }
  }
}

TEST(WorkerPool, ManyRunsInARowEachWaitForAllTheirCalls) {
  WorkerPool pool(4);
  std::atomic<int> total{0};
  for (int run = 0; run < 500; ++run) {
    std::vector<int> done(7, 0);  // each index by one thread only: no lock
    auto s = pool.Run(7, [&](int i) {
      done[static_cast<std::size_t>(i)] = run + 1;
      ++total;
      return core::Status{};
    });
    ASSERT_TRUE(s.ok());
    // Run returned: every call of this run has finished (and none of the next has started).
    ASSERT_EQ(done, std::vector<int>(7, run + 1)) << run;
    ASSERT_EQ(total.load(), 7 * (run + 1));
  }
}

TEST(WorkerPool, ReturnsTheErrorOfTheLowestFailedIndexAndStillCallsEveryIndex) {
  for (int threads = 1; threads <= 4; ++threads) {
    WorkerPool pool(threads);
    std::vector<std::atomic<int>> calls(100);
    auto s = pool.Run(100, [&](int i) -> core::Status {
      ++calls[static_cast<std::size_t>(i)];
      if (i == 3) {
        // The lowest failure ends last: the result must not depend on which error came first.
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        return core::Error{"index 3"};
      }
      if (i == 60 || i == 99) return core::Error{"index " + std::to_string(i)};
      return {};
    });
    ASSERT_FALSE(s.ok()) << threads;
    EXPECT_EQ(s.message(), "index 3") << threads;
    for (std::size_t i = 0; i < calls.size(); ++i) EXPECT_EQ(calls[i].load(), 1) << i;
    // The next run starts clean.
    core::Status again = core::Error{"not run"};
    EXPECT_EQ(Calls(pool, 10, &again), std::vector<int>(10, 1));
    EXPECT_TRUE(again.ok()) << again.message();
  }
}

TEST(WorkerPool, FewerThanOneThreadRunsOnTheCallingThread) {
  WorkerPool pool(0);
  const auto me = std::this_thread::get_id();
  int calls = 0;
  auto s = pool.Run(5, [&](int) {
    EXPECT_EQ(std::this_thread::get_id(), me);
    ++calls;
    return core::Status{};
  });
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(calls, 5);
}

}  // namespace
}  // namespace fast::spacecraft
