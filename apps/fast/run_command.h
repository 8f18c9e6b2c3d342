// `fast run SCENARIO.yaml [--out DIR] [--duration S] [--seed N] [--mode lockstep|realtime]
// [--timing global|local] [--threads N] [--fsw-processes] [--processes]`: runs a scenario and writes
// its run directory (embedded, or one process per spacecraft: fast/run/processes.h).
// `fast spacecraft SCENARIO.yaml --name N --server HOST:PORT [--out DIR] [--duration S] [--seed N]
// [--fsw-processes] [--run NAME]`: one spacecraft of a run over several processes or hosts.
// `fast merge DIR`: summary.json and events.jsonl from the spacecraft processes' parts in DIR.
// `fast launch SCENARIO.yaml --server HOST:PORT [--hosts H1,H2,...] [--out DIR]`: prints a bash
// script that starts the server here and each spacecraft on its host (ssh), gathers and merges.
#pragma once

#include <CLI/CLI.hpp>

namespace fast::apps {

void AddRunCommand(CLI::App& app);

}  // namespace fast::apps
