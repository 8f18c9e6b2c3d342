/* The flight-software program convention (fsw/CMakeLists.txt, fsw_app): a program is an entry
 * point `int NAME_main(int argc, char** argv)` that returns when the run ends (never exit(), and no
 * global state, so the simulator can run it as a thread); FSW_APP_MAIN(NAME_main) adds main() to
 * the standalone build of the same source. */
#ifndef FSW_APP_H
#define FSW_APP_H

#ifdef __cplusplus
extern "C" {
#endif

int rate_damping_main(int argc, char** argv);

#ifdef __cplusplus
}
#endif

#ifdef FSW_APP_STANDALONE
#define FSW_APP_MAIN(entry)         \
  int main(int argc, char** argv) { \
    return entry(argc, argv);       \
  }
#else
#define FSW_APP_MAIN(entry)
#endif

#endif /* FSW_APP_H */
