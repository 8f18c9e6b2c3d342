// `fast fsw PROGRAM [ARGS...]`: hosts a flight-software program of this build (fsw/apps) as this
// process, against the reflective-memory block its arguments name (--block NAME): the same entry
// point `fast run` starts as a thread in the embedded mode, so the code is the same either way.
// `fast fsw --list` prints the programs. The arguments go to the program untouched.
#pragma once

namespace fast::apps {

// argv[0] is "fast", argv[1] "fsw". Returns the program's exit status (2: unknown program).
int FswMain(int argc, char** argv);

}  // namespace fast::apps
