// Factories of the concrete integrators (internal to the integrate layer).
#pragma once

#include <memory>

#include "fast/integrate/integrator.h"

namespace fast::integrate {

std::unique_ptr<Integrator> MakeEuler(double max_step);
std::unique_ptr<Integrator> MakeRk4(double max_step);
core::Result<std::unique_ptr<Integrator>> MakeCvode(const IntegratorOptions& options);

// Refuses a state of another method than `method`, naming both.
core::Status CheckMethod(const char* method, const IntegratorState& s);

}  // namespace fast::integrate
