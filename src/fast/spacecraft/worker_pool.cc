#include "fast/spacecraft/worker_pool.h"

#include <algorithm>

namespace fast::spacecraft {

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lock(mu_);
    quit_ = true;
  }
  cv_.notify_all();
  for (auto& t : helpers_) t.join();
}

void WorkerPool::Work() {
  for (;;) {
    const int i = next_.fetch_add(1);
    if (i >= n_) return;
    auto s = (*f_)(i);
    if (!s.ok()) errors_[static_cast<std::size_t>(i)] = std::move(s);
  }
}

core::Status WorkerPool::Run(int n, const std::function<core::Status(int)>& f) {
  n_ = n;
  f_ = &f;
  errors_.assign(static_cast<std::size_t>(std::max(0, n)), core::Status{});
  next_.store(0);
  const int helpers = std::min(threads_, n) - 1;
  if (helpers > 0) {
    while (static_cast<int>(helpers_.size()) < threads_ - 1) {
      helpers_.emplace_back([this] {
        std::uint64_t seen = 0;
        for (;;) {
          std::unique_lock lock(mu_);
          cv_.wait(lock, [&] { return quit_ || generation_ != seen; });
          if (quit_) return;
          seen = generation_;
          lock.unlock();
          Work();
          lock.lock();
          if (--busy_ == 0) done_cv_.notify_one();
        }
      });
    }
    {
      std::lock_guard lock(mu_);
      busy_ = static_cast<int>(helpers_.size());
      ++generation_;
    }
    cv_.notify_all();
  }
  Work();
  if (helpers > 0) {
    std::unique_lock lock(mu_);
    done_cv_.wait(lock, [&] { return busy_ == 0; });
  }
  f_ = nullptr;
  for (auto& e : errors_)
    if (!e.ok()) return e;
  return {};
}

}  // namespace fast::spacecraft
