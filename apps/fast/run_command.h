// `fast run SCENARIO.yaml [--out DIR] [--duration S] [--seed N] [--mode lockstep|realtime]
// [--timing global|local] [--threads N]`: runs a scenario and writes its run directory.
#pragma once

#include <CLI/CLI.hpp>

namespace fast::apps {

void AddRunCommand(CLI::App& app);

}  // namespace fast::apps
