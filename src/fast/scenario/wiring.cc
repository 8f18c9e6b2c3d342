#include "fast/scenario/wiring.h"

#include <array>

namespace fast::scenario {

spacecraft::Timing ToSpacecraftTiming(TimingSpec::Timing t) {
  return t == TimingSpec::Timing::kLocal ? spacecraft::Timing::kLocal : spacecraft::Timing::kGlobal;
}

spacecraft::SpacecraftOptions SpacecraftOptionsFor(const FormationSpec& spec, const SpacecraftSpec& s) {
  spacecraft::SpacecraftOptions o;
  o.name = s.name;
  o.id = s.id;
  o.seed = spec.seed;
  o.timing = ToSpacecraftTiming(spec.timing.timing);
  o.clock = s.clock.ToSclkParams();
  o.host_clock = s.clock.host;
  o.pps = spec.timing.pps;
  o.pps_period = core::SimTime::FromSeconds(spec.timing.pps_period_s);
  o.pps_max_rate_error = spec.timing.pps_max_rate_error;
  o.rti_divider = spec.timing.rti_divider;
  o.telemetry_divider = spec.telemetry.rate_divider;
  const IntegratorSpec& in = spec.integrator;
  o.integrator.method = std::array{"euler", "rk4", "cvode"}[static_cast<int>(in.method)];
  o.integrator.max_step = in.max_step_s;
  o.integrator.cvode_method = in.bdf ? "bdf" : "adams";
  o.integrator.rtol = in.rtol;
  o.integrator.atol = in.atol;
  return o;
}

core::Result<std::unique_ptr<spacecraft::Spacecraft>> MakeSpacecraft(const FormationSpec& spec,
                                                                     const SpacecraftSpec& s) {
  auto sc = spacecraft::Spacecraft::Create(*s.model, SpacecraftOptionsFor(spec, s));
  if (!sc.ok()) return sc.error();
  (*sc)->system().SetState(dynamics::State{s.q0, s.u0});
  return sc;
}

}  // namespace fast::scenario
