/* The registry of the build's flight-software programs (generated from fsw/CMakeLists.txt): the
 * entry point of a program by name, so the simulator (embedded mode) and `fast fsw` run any
 * program of fsw/apps as a thread without naming it in their code. */
#ifndef FSW_REGISTRY_H
#define FSW_REGISTRY_H

#ifdef __cplusplus
extern "C" {
#endif

typedef int (*fsw_entry)(int argc, char** argv);

/* The entry point NAME_main of program `name`, or a null pointer. */
fsw_entry fsw_find_program(const char* name);
/* The i-th program's name (i from 0), or a null pointer past the last. */
const char* fsw_program_name(unsigned i);

#ifdef __cplusplus
}
#endif

#endif /* FSW_REGISTRY_H */
