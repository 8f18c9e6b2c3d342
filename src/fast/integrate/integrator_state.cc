// The byte form of IntegratorState (Integrator::Save / Load) and the checks every method shares.
#include <fmt/format.h>

#include "fast/integrate/integrators_impl.h"

namespace fast::integrate {
namespace {

// The checkpoint tag of a method's state.
std::string_view CodeOf(std::string_view method) {
  if (method == "euler") return "EULR";
  if (method == "rk4") return "RK4";
  if (method == "cvode") return "CVOD";
  return "INTG";
}

}  // namespace

core::Status CheckMethod(const char* method, const IntegratorState& s) {
  if (s.method == method) return {};
  return core::Error{fmt::format("integrator '{}': refused a state of '{}'", method, s.method)};
}

void Integrator::Save(core::StateWriter& w) const {
  const IntegratorState s = state();
  w.Tag(CodeOf(s.method), "");
  if (s.method != "cvode") {
    w.Put(s.stats.steps);
    w.Put(s.stats.rhs_evals);
    w.Put(s.stats.reinits);
    return;
  }
  w.Put(s.stats.reinits);
  w.Put(s.stats.steps);
  w.Put(s.stats.rhs_evals);
  w.Put<std::uint8_t>(s.has_history ? 1 : 0);
  if (!s.has_history) return;
  const CvodeHistory& h = s.history;
  w.Put(h.epoch);
  w.Put(h.t_last);
  w.PutVector(h.x_last);
  w.Put(h.start_t);
  w.PutVector(h.start_x);
  w.Put(h.start_tout);
  w.Put(h.steps);
  w.Put(h.rhs_evals);
}

void Integrator::Load(core::StateReader& r) {
  IntegratorState s;
  s.method = name();
  if (!r.Expect(CodeOf(s.method), "")) return;
  if (s.method != "cvode") {
    r.Get(s.stats.steps);
    r.Get(s.stats.rhs_evals);
    r.Get(s.stats.reinits);
  } else {
    r.Get(s.stats.reinits);
    r.Get(s.stats.steps);
    r.Get(s.stats.rhs_evals);
    s.has_history = r.Get<std::uint8_t>() != 0;
    if (s.has_history) {
      CvodeHistory& h = s.history;
      r.Get(h.epoch);
      r.Get(h.t_last);
      r.GetVector(h.x_last);
      r.Get(h.start_t);
      r.GetVector(h.start_x);
      r.Get(h.start_tout);
      r.Get(h.steps);
      r.Get(h.rhs_evals);
    }
  }
  if (!r.ok()) return;
  if (auto st = set_state(s); !st.ok()) r.Fail(st.message());
}

}  // namespace fast::integrate
