// The `fast` command.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "demo_dynamics.h"
#include "run_command.h"
#include "server_command.h"

int main(int argc, char** argv) {
  try {
    CLI::App app{"FAST: Formation Algorithms and Simulation Testbed"};
    app.require_subcommand(1);
    fast::apps::AddDemoCommand(app);
    fast::apps::AddServerCommands(app);
    fast::apps::AddRunCommand(app);
    CLI11_PARSE(app, argc, argv);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fast: %s\n", e.what());
    return 1;
  }
}
