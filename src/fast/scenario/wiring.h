// From a scenario's spacecraft to a spacecraft simulation: the executive's options (name, id, run
// seed, timing, clock, PPS, RTI and telemetry rates, RK4) and the initial state. Devices follow
// with CreateDevices once every spacecraft is in its formation (relative sensors resolve targets).
#pragma once

#include <memory>

#include "fast/scenario/scenario.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::scenario {

spacecraft::Timing ToSpacecraftTiming(TimingSpec::Timing t);
spacecraft::SpacecraftOptions SpacecraftOptionsFor(const FormationSpec& spec, const SpacecraftSpec& s);
// Creates the spacecraft on s.model (which must outlive it) with its initial state set.
core::Result<std::unique_ptr<spacecraft::Spacecraft>> MakeSpacecraft(const FormationSpec& spec,
                                                                     const SpacecraftSpec& s);

}  // namespace fast::scenario
