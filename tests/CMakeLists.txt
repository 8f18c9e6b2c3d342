# Cross-layer and integration tests.
add_subdirectory(simbody)
add_subdirectory(layering)  # each library includes only the layers it links; test helpers live with the tests
add_subdirectory(format)    # every tracked C/C++ source is clang-formatted
add_subdirectory(package)
add_subdirectory(scenarios)  # broken scenario files: fast run refuses each with its message
add_subdirectory(fct)        # the FCT formation flight software and its scenarios
add_subdirectory(formation5)  # the TPF-I five-spacecraft formation (scenarios/formation5.yaml) and its flight software
add_subdirectory(ppc)        # flight software built for PowerPC, run under qemu-ppc (fsw: {arch: ppc})
add_subdirectory(rundir)      # run directories: names, --out, --overwrite, full disk, interrupted runs
add_subdirectory(checkpoint)  # fast run --checkpoint-every / --resume: resumed runs end as uninterrupted ones
add_subdirectory(realtime)    # fast run --mode realtime --processes: distributed real time with the head node's PPS
add_subdirectory(browser)    # the viewer in headless Chromium, labels browser and slow
