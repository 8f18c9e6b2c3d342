// The `fast` command.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <exception>

#include "demo_dynamics.h"
#include "fsw_command.h"
#include "run_command.h"
#include "server_command.h"
#include "view_command.h"

int main(int argc, char** argv) {
  // `fast fsw PROGRAM ARGS...`: the program's arguments are its own, not ours to parse.
  if (argc >= 2 && std::strcmp(argv[1], "fsw") == 0) return fast::apps::FswMain(argc, argv);
  try {
    CLI::App app{"FAST: Formation Algorithms and Simulation Testbed"};
    app.require_subcommand(1);
    fast::apps::AddDemoCommand(app);
    fast::apps::AddServerCommands(app);
    fast::apps::AddRunCommand(app);
    fast::apps::AddViewCommand(app);
    CLI11_PARSE(app, argc, argv);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fast: %s\n", e.what());
    return 1;
  }
}
