// `fast server` (the HYDRA server), `fast hydra-demo` (a provider or consumer of a demo Service)
// and `fast hydra-ctl` (run control: start, pause, stop).
#pragma once

#include <CLI/CLI.hpp>

namespace fast::apps {

// Registers the subcommands on `app`. A failing command throws CLI::RuntimeError(1), which
// CLI11_PARSE / app.exit() turn into the exit code.
void AddServerCommands(CLI::App& app);

}  // namespace fast::apps
