// `fast demo`: a spacecraft with every joint type and two flexible solar arrays, integrated with each
// integrator; prints what it did (conservation, deflections, cost per step).
#pragma once

#include <CLI/CLI.hpp>

namespace fast::apps {

void AddDemoCommand(CLI::App& app);

}  // namespace fast::apps
