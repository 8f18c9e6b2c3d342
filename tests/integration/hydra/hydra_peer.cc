// A stand-in for the `fast` executable in the multi-process tests: the same server, hydra-demo and
// hydra-ctl commands (apps/fast/server_command.cc) plus raw DDS connector ends.
#include <csignal>
#include <iostream>

#include "apps/fast/server_command.h"
#include "fast/hydra/demo.h"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void OnStop(int /*sig*/) {
  g_stop.store(true);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app("hydra_peer: HYDRA test peer");
  app.require_subcommand(1);
  fast::apps::AddServerCommands(app);
  std::string link;
  CLI::App* w = app.add_subcommand("dds-writer", "raw DDS writer end (no server)");
  w->add_option("link", link)->required();
  w->callback([&] {
    std::signal(SIGTERM, OnStop);
    if (fast::hydra::RunDdsWriter(link, g_stop, std::cout) != 0) {
      throw CLI::RuntimeError(1);
    }
  });
  CLI::App* r = app.add_subcommand("dds-reader", "raw DDS reader end (no server)");
  r->add_option("link", link)->required();
  r->callback([&] {
    std::signal(SIGTERM, OnStop);
    if (fast::hydra::RunDdsReader(link, g_stop, std::cout) != 0) {
      throw CLI::RuntimeError(1);
    }
  });
  CLI11_PARSE(app, argc, argv);
  return 0;
}
