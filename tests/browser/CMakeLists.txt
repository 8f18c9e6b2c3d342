# Browser tests of the viewer, labels `browser` and `slow`: Debian's Chromium (/usr/bin/chromium)
# driven headless by playwright-core (web/node_modules) from node. Screenshots are kept in
# ${CMAKE_CURRENT_BINARY_DIR}/artifacts. Not registered, with a message, without the viewer page
# (fast_web), Chromium or playwright-core; under FAST_REQUIRE_ALL (CI) that is a configure error.
#   browser_page     the page alone against a synthesised run document (fixture.mjs) served by node:
#                    replay of 3 robots (canvas, series, slider, follow, no outside request), 30
#                    spacecraft in space, a simulated live stream (advance, pause, resume, stop)
#   browser_fct_run  (setup) fast run scenarios/fct.yaml --duration 30 into fct-run/
#   browser_replay   fast view fct-run --port 0: canvas not blank, one series per robot, the slider
#                    moves time and robots, the robots start where fct.yaml puts them
#   browser_report   fct-run/report.html from file:// with no server: summary table, every plot drawn
#   browser_live     fast run scenarios/fct.yaml --view: streamed time advances, pause holds it,
#                    resume advances it, stop ends the run
set(FAST_CHROMIUM /usr/bin/chromium CACHE FILEPATH "Chromium for the browser tests")
set(_skip "")
if(NOT FAST_WEB_VIEWER_HTML)
  set(_skip "the viewer page is not built (fast_web skipped; packages nodejs and npm, scripts/setup)")
elseif(NOT EXISTS ${FAST_CHROMIUM})
  set(_skip "${FAST_CHROMIUM} not found (package chromium, scripts/packages.d/view.list)")
elseif(NOT EXISTS ${PROJECT_SOURCE_DIR}/web/node_modules/playwright-core/package.json)
  set(_skip "web/node_modules/playwright-core missing (scripts/setup runs npm ci --prefix web)")
endif()
if(_skip)
  fast_optional_missing("browser tests" "${_skip}")
  return()
endif()

set(_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(_art ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
set(_env "FAST_CHROMIUM=${FAST_CHROMIUM};FAST_WEB_DIR=${PROJECT_SOURCE_DIR}/web")

add_test(NAME browser_page
         COMMAND ${FAST_NODE} ${_dir}/page.test.mjs --viewer ${FAST_WEB_VIEWER_HTML} --artifacts ${_art})
fast_test_properties(browser_page SLOW LABELS browser TIMEOUT 120)

# Through the real server and report (`fast view`, `fast run --view`, report.html).
set(_run ${CMAKE_CURRENT_BINARY_DIR}/fct-run)
add_test(NAME browser_fct_run
         COMMAND $<TARGET_FILE:fast> run ${PROJECT_SOURCE_DIR}/scenarios/fct.yaml --duration 30 --out ${_run} --overwrite)
fast_test_properties(browser_fct_run SLOW LABELS browser TIMEOUT 120 PROPERTIES FIXTURES_SETUP browser_fct)
add_test(NAME browser_replay
         COMMAND ${FAST_NODE} ${_dir}/replay.test.mjs --fast $<TARGET_FILE:fast> --run-dir ${_run} --artifacts ${_art})
add_test(NAME browser_report
         COMMAND ${FAST_NODE} ${_dir}/report.test.mjs --run-dir ${_run} --artifacts ${_art})
fast_test_properties(browser_replay browser_report SLOW LABELS browser TIMEOUT 120
                     PROPERTIES FIXTURES_REQUIRED browser_fct)
add_test(NAME browser_live
         COMMAND ${FAST_NODE} ${_dir}/live.test.mjs --fast $<TARGET_FILE:fast> --scenario ${PROJECT_SOURCE_DIR}/scenarios/fct.yaml
                 --out ${CMAKE_CURRENT_BINARY_DIR}/fct-live --artifacts ${_art})
fast_test_properties(browser_live SLOW LABELS browser TIMEOUT 120)
set_tests_properties(browser_page browser_replay browser_report browser_live PROPERTIES ENVIRONMENT "${_env}")
