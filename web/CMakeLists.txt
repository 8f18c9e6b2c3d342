# The viewer page (web/PROTOCOL.md): web/src bundled by esbuild (web/build.mjs) into ONE
# self-contained ${CMAKE_BINARY_DIR}/web/viewer.html (three.js, uPlot, the page's JS and CSS inline),
# rebuilt when a source, build.mjs or the installed packages change. Target: fast_web (in ALL).
# Nothing is downloaded here: web/node_modules comes from `npm ci` in scripts/setup. Without Node.js
# or without web/node_modules, fast_web is skipped with a message (the C++ build goes on; fast view
# and report.html then say the page was not built); under FAST_REQUIRE_ALL (CI) that is an error.
find_program(FAST_NODE NAMES node nodejs)
set(_web_missing "")
if(NOT FAST_NODE)
  set(_web_missing "Node.js not found (package nodejs, scripts/packages.d/view.list)")
else()
  foreach(_pkg esbuild three uplot)
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/${_pkg}/package.json)
      set(_web_missing "web/node_modules/${_pkg} missing (scripts/setup runs npm ci --prefix web; npm is "
                       "package npm, scripts/packages.d/view.list)")
      break()
    endif()
  endforeach()
endif()
if(_web_missing)
  fast_optional_missing("fast_web (the viewer page)" "${_web_missing}")
  set(FAST_WEB_VIEWER_HTML "" CACHE INTERNAL "the bundled viewer page (empty: not built)")
  return()
endif()

set(_viewer ${CMAKE_BINARY_DIR}/web/viewer.html)
file(GLOB_RECURSE _web_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
add_custom_command(
  OUTPUT ${_viewer}
  COMMAND ${FAST_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${_viewer}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${_web_sources} ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.package-lock.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "Bundling the viewer page (web/ -> web/viewer.html)"
  VERBATIM)
add_custom_target(fast_web ALL DEPENDS ${_viewer})
set(FAST_WEB_VIEWER_HTML ${_viewer} CACHE INTERNAL "the bundled viewer page (empty: not built)")
