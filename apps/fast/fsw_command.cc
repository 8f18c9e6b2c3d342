#include "fsw_command.h"

#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

#include "fast/run/processes.h"
#include "fsw_registry.h"

namespace fast::apps {

int FswMain(int argc, char** argv) {
  auto list = [](std::FILE* out) {
    for (unsigned i = 0; fsw_program_name(i) != nullptr; ++i)
      std::fprintf(out, "  %s\n", fsw_program_name(i));
  };
  if (argc < 3 || std::strcmp(argv[2], "--help") == 0 || std::strcmp(argv[2], "-h") == 0) {
    std::fprintf(argc < 3 ? stderr : stdout,
                 "usage: fast fsw PROGRAM [ARGS...]   (or fast fsw --list)\nprograms of this build:\n");
    list(argc < 3 ? stderr : stdout);
    return argc < 3 ? 2 : 0;
  }
  if (std::strcmp(argv[2], "--list") == 0) {
    list(stdout);
    return 0;
  }
  // Started by a simulation (fast run, fast spacecraft): die with it rather than wait forever on
  // a block nobody drives.
  if (!run::FollowSupervisor(SIGKILL)) return 1;
  const fsw_entry entry = fsw_find_program(argv[2]);
  if (entry == nullptr) {
    std::fprintf(stderr, "fast fsw: unknown flight-software program '%s'; programs of this build:\n",
                 argv[2]);
    list(stderr);
    return 2;
  }
  // The program sees itself as argv[0], then its own arguments.
  return entry(argc - 2, argv + 2);
}

}  // namespace fast::apps
