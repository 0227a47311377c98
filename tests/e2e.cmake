# tests/e2e.cmake — the dashboard's headless-browser test (tests/e2e/), and a node unit
# test of the dashboard's pure modules. Needs node, npm (dashboard_deps runs `npm ci`),
# the railimpactd target and Debian's /usr/bin/chromium (scripts/setup-deps.sh test).
include(${CMAKE_SOURCE_DIR}/dashboard/deps.cmake)
find_program(RI_NODE node)
if(RI_NODE)
  add_test(NAME dashboard_unit
           COMMAND ${RI_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/e2e/unit.test.mjs)
  set_tests_properties(dashboard_unit PROPERTIES TIMEOUT 60 LABELS dashboard)
endif()
if(RI_NODE AND TARGET dashboard_deps AND TARGET railimpactd)
  add_test(NAME dashboard_e2e
           COMMAND ${RI_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e/dashboard.e2e.mjs
                   --railimpactd $<TARGET_FILE:railimpactd>
                   --dashboard ${CMAKE_SOURCE_DIR}/dashboard)
  # screenshots and artifacts in the build dir; RI_UPDATE_SCREENSHOTS=1 also refreshes
  # docs/screenshots/
  set_tests_properties(dashboard_e2e PROPERTIES
    TIMEOUT 480 LABELS dashboard RUN_SERIAL TRUE
    ENVIRONMENT "RI_E2E_ARTIFACTS=${CMAKE_BINARY_DIR}/tests/e2e-artifacts")
elseif(RI_NODE)
  message(STATUS "dashboard_e2e: not registered (needs npm and the railimpactd target)")
endif()
