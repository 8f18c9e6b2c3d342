# Viewer rendering benchmark: `bench_view --json bench/results/view.json` loads the bundled
# viewer page (fast_web) in headless Chromium's software renderer (SwiftShader) with a synthesised run
# of 3 robots in the room and of 100 spacecraft in space, plays it and writes the median frames per
# second of each as rows {"spacecraft": N, "fps": ...}. bench_view is a script running
# bench/view/bench_view.mjs with node; it needs the page, Chromium and web/node_modules.
if(NOT FAST_WEB_VIEWER_HTML OR NOT EXISTS ${PROJECT_SOURCE_DIR}/web/node_modules/playwright-core/package.json)
  message(STATUS "bench_view: skipped (the viewer page is not built or playwright-core is missing)")
  return()
endif()
set(_script ${CMAKE_CURRENT_BINARY_DIR}/bench_view)
file(CONFIGURE OUTPUT ${_script} CONTENT [[#!/bin/sh
# bench_view [--json FILE] [--seconds S] [--spacecraft 3,100]: see bench/view/CMakeLists.txt
exec "@FAST_NODE@" "@CMAKE_CURRENT_SOURCE_DIR@/bench_view.mjs" --viewer "@FAST_WEB_VIEWER_HTML@" "$@"
]] @ONLY)
file(CHMOD ${_script} PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
add_custom_target(bench_view SOURCES bench_view.mjs)
add_dependencies(bench_view fast_web)
