/* fsw-ppc PROGRAM [ARGS...]: every flight-software program of the build in one static executable,
 * the program chosen by name through the registry (fsw/apps/fsw_registry.h) - the PowerPC
 * counterpart of `fast fsw PROGRAM ARGS...`, which `fast run` starts as
 *   qemu-ppc -cpu 750 fsw-ppc PROGRAM --block NAME ...   (fsw: {arch: ppc}; src/fast/run/fsw_hosting.h)
 * `fsw-ppc --list` prints the programs. Started by a simulation (FAST_SUPERVISOR_PID in the
 * environment, as `fast run` sets it), it dies with the simulation rather than wait on a block
 * nobody drives: its parent must be that process, and the kernel kills it when the parent goes. */
#define _GNU_SOURCE
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "fsw_registry.h"

static void list(FILE* out) {
  unsigned i;
  for (i = 0; fsw_program_name(i) != NULL; ++i) fprintf(out, "  %s\n", fsw_program_name(i));
}

/* The same rule as fast::run::FollowSupervisor (src/fast/run/processes.h). */
static int follow_supervisor(void) {
  const char* v = getenv("FAST_SUPERVISOR_PID");
  long want;
  if (v == NULL || *v == '\0') return 1;
  want = strtol(v, NULL, 10);
  if (want <= 0) return 1;
  if ((long)getppid() != want) return 0;
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  return (long)getppid() == want;
}

int main(int argc, char** argv) {
  fsw_entry entry;
  if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
    fprintf(argc < 2 ? stderr : stdout,
            "usage: %s PROGRAM [ARGS...]   (or --list)\nprograms of this build:\n", argv[0]);
    list(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (strcmp(argv[1], "--list") == 0) {
    list(stdout);
    return 0;
  }
  if (!follow_supervisor()) return 1;
  entry = fsw_find_program(argv[1]);
  if (entry == NULL) {
    fprintf(stderr, "%s: unknown flight-software program '%s'; programs of this build:\n", argv[0], argv[1]);
    list(stderr);
    return 2;
  }
  /* The program sees itself as argv[0], then its own arguments. */
  return entry(argc - 1, argv + 1);
}
