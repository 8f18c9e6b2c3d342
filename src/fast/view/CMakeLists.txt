# The viewer's data, report and server: fast view, fast run --view, report.html.
find_package(yaml-cpp REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Boost.Beast and Asio, header-only (libboost-dev)

# The bundled page: web/'s build (target fast_web) writes ${CMAKE_BINARY_DIR}/web/viewer.html. It is
# copied beside us on every build (rewritten only when it changes; empty when it was not built, e.g.
# without Node.js) and embedded in the binary by viewer_embed.cc (.incbin).
if(DEFINED FAST_WEB_VIEWER_HTML)  # set by web/ (empty when it could not build the page)
  set(FAST_VIEWER_HTML_SOURCE "${FAST_WEB_VIEWER_HTML}")
else()
  set(FAST_VIEWER_HTML_SOURCE ${CMAKE_BINARY_DIR}/web/viewer.html)
endif()
set(FAST_VIEWER_HTML_COPY ${CMAKE_CURRENT_BINARY_DIR}/viewer.html)
add_custom_target(fast_view_html
  COMMAND ${CMAKE_COMMAND} "-DSRC=${FAST_VIEWER_HTML_SOURCE}" -DDST=${FAST_VIEWER_HTML_COPY}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_viewer.cmake
  BYPRODUCTS ${FAST_VIEWER_HTML_COPY}
  COMMENT "viewer.html for embedding"
  VERBATIM)
# web/ may be configured after us: look for its target at the end of the top directory.
function(_fast_view_web_dependency)
  if(TARGET fast_web)
    add_dependencies(fast_view_html fast_web)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL _fast_view_web_dependency)

fast_layer(view SOURCES document.cc report.cc server.cc live.cc viewer_embed.cc
           DEPS FAST::run FAST::scenario FAST::telemetry FAST::hydra fmt::fmt NO_INSTALL)
target_link_libraries(fast_view PRIVATE yaml-cpp Boost::headers)
target_compile_definitions(fast_view PRIVATE FAST_VIEWER_HTML_PATH="${FAST_VIEWER_HTML_COPY}")
set_source_files_properties(viewer_embed.cc PROPERTIES OBJECT_DEPENDS ${FAST_VIEWER_HTML_COPY})
add_dependencies(fast_view fast_view_html)

fast_test(view_test SOURCES document_test.cc report_test.cc server_test.cc live_test.cc command_test.cc
          DEPS FAST::view FAST::run LABELS concurrent)
if(TARGET view_test)
  target_link_libraries(view_test PRIVATE Boost::headers yaml-cpp)
  target_compile_definitions(view_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(view_test fast)
endif()
