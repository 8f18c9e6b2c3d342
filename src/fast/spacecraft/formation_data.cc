#include "fast/spacecraft/formation_data.h"

#include <fmt/format.h>

namespace fast::spacecraft {

namespace {

template <typename Part>
std::vector<std::uint8_t> BytesOf(const Part& p) {
  core::StateWriter w;
  p.Save(w);
  return std::move(w.bytes());
}

// Loads a part from its bytes; the reader's error, under `what`, if they do not fit it.
template <typename Part>
core::Status LoadBytes(Part& p, const std::vector<std::uint8_t>& bytes, const char* what) {
  core::StateReader r(bytes);
  p.Load(r);
  if (r.ok() && r.remaining() != 0) r.Fail(fmt::format("{} bytes left over", r.remaining()));
  if (!r.ok()) return core::Error{fmt::format("formation: {}: {}", what, r.error())};
  return {};
}

}  // namespace

FormationData Capture(const Formation& f) {
  FAST_CHECK(f.started_ && !f.finished_, "Capture outside a run");
  FormationData d;
  d.now = f.now_;
  d.window = f.window_;
  d.exchanges = f.xs_;
  d.exchange = BytesOf(f.exchange_);
  d.board = BytesOf(f.board_);
  d.has_links = f.links_ != nullptr;
  if (f.links_) d.links = BytesOf(*f.links_);
  d.local = f.local_;
  d.spacecraft.reserve(f.local_.size());
  for (int i : f.local_) d.spacecraft.push_back(f.sc_[static_cast<std::size_t>(i)]->data());
  return d;
}

core::Status Restore(Formation& f, const FormationData& d) {
  if (!f.started_ || f.finished_) return core::Error{"formation: Restore outside a run"};
  if (d.local != f.local_ || d.spacecraft.size() != d.local.size())
    return core::Error{fmt::format("formation: data of {} local spacecraft where it runs {}",
                                   d.spacecraft.size(), f.local_.size())};
  if (d.window != f.window_)
    return core::Error{
        fmt::format("formation: data with a {} ns window, this one's is {} ns", d.window.ns, f.window_.ns)};
  if (d.has_links != (f.links_ != nullptr)) return core::Error{"formation: data with other ISC links"};
  for (std::size_t k = 0; k < d.local.size(); ++k)
    if (auto st = f.sc_[static_cast<std::size_t>(d.local[k])]->CheckData(d.spacecraft[k]); !st.ok())
      return st;
  if (auto st = LoadBytes(f.exchange_, d.exchange, "exchange"); !st.ok()) return st;
  if (auto st = LoadBytes(f.board_, d.board, "relative board"); !st.ok()) return st;
  if (f.links_) {
    if (auto st = LoadBytes(*f.links_, d.links, "links"); !st.ok()) return st;
  }
  for (std::size_t k = 0; k < d.local.size(); ++k) {
    const core::Status st = f.sc_[static_cast<std::size_t>(d.local[k])]->set_data(d.spacecraft[k]);
    FAST_CHECK(st.ok(), "checked spacecraft data was refused");
  }
  f.now_ = d.now;
  f.xs_ = d.exchanges;
  return {};
}

}  // namespace fast::spacecraft
