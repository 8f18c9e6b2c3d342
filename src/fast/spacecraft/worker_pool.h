// The lockstep worker pool (DESIGN.md section 2): runs f(i) for every i in [0, n) on up to k
// threads (the calling thread and k - 1 helpers) and waits for all of them. Indices are taken in
// any order, one at a time from a shared counter; each f(i) must touch only what belongs to i, so
// which thread ran which index, and the thread count, change no result. The helpers are started at
// the first Run that needs them and wait for the next Run between calls (a generation counter).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "fast/core/error.h"

namespace fast::spacecraft {

class WorkerPool {
 public:
  // `threads` counts the calling thread; below 1 is taken as 1.
  explicit WorkerPool(int threads) : threads_(threads) {}
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Calls f(i) exactly once for each i in [0, n) and returns when every call has: the error of the
  // lowest i whose call failed, whichever thread ran it, or OK. Calls from one thread at a time.
  core::Status Run(int n, const std::function<core::Status(int)>& f);
  int threads() const { return threads_; }

 private:
  void Work();

  int threads_;
  std::vector<std::thread> helpers_;
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  std::uint64_t generation_ = 0;  // one per Run the helpers take part in
  int busy_ = 0;                  // helpers still working on this generation
  bool quit_ = false;
  // This Run's work: read by the helpers after they see its generation.
  int n_ = 0;
  const std::function<core::Status(int)>* f_ = nullptr;
  std::atomic<int> next_{0};
  std::vector<core::Status> errors_;  // by index
};

}  // namespace fast::spacecraft
