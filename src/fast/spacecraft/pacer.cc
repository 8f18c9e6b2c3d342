#include "fast/spacecraft/pacer.h"

#include <algorithm>

namespace fast::spacecraft {

std::int64_t TickPacer::Wait(SimTime t) {
  const std::int64_t late = wait_.WaitUntil(Deadline(t));
  lateness_.push_back(late);
  return late;
}

bool TickPacer::TickDone(SimTime t, SimTime next, std::int64_t now_ns) {
  ++ticks_;
  const std::int64_t over = now_ns - Deadline(next);
  if (over <= 0) {
    Close();
    return false;
  }
  ++overruns_;
  if (open_.ticks == 0) open_.from = t;
  open_.to = t;
  ++open_.ticks;
  open_.worst_ns = std::max(open_.worst_ns, over);
  return true;
}

void TickPacer::Close() {
  if (open_.ticks == 0) return;
  if (episodes_.size() < kOverrunsRecorded) {
    episodes_.push_back(open_);
  } else {
    auto least = std::min_element(episodes_.begin(), episodes_.end(),
                                  [](const Overrun& a, const Overrun& b) { return a.worst_ns < b.worst_ns; });
    if (least->worst_ns < open_.worst_ns) {
      episodes_.erase(least);
      episodes_.push_back(open_);
    }
  }
  open_ = {};
}

void TickPacer::Finish() {
  Close();
  std::sort(episodes_.begin(), episodes_.end(),
            [](const Overrun& a, const Overrun& b) { return a.from < b.from; });
}

}  // namespace fast::spacecraft
