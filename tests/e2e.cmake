# tests/e2e.cmake — the dashboard's headless-browser tests (tests/e2e/: the single-joint
# page, dashboard_e2e, and the network inventory page, dashboard_inventory_e2e), and a
# node unit test of the dashboard's pure modules. Needs node, the railimpactd target, the
# npm packages (dashboard_deps runs `npm ci`) and Debian's /usr/bin/chromium
# (scripts/setup-deps.sh test); without the last two the browser tests skip.
include(${CMAKE_SOURCE_DIR}/dashboard/deps.cmake)
find_program(RI_NODE node)
if(RI_NODE)
  add_test(NAME dashboard_unit
           COMMAND ${RI_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/e2e/unit.test.mjs)
  set_tests_properties(dashboard_unit PROPERTIES TIMEOUT 60 LABELS dashboard)
endif()
if(RI_NODE AND TARGET railimpactd)
  # Without the npm packages (npm missing, or `npm ci` failed: dashboard/deps.cmake) or
  # without Chromium the test skips (exit 77, SKIP_RETURN_CODE) and says why; it never fails
  # for that.
  set(_ri_e2e_need ${RI_DASHBOARD_DIR}/node_modules/playwright-core/package.json)
  foreach(f ${RI_DASHBOARD_NPM_FILES})
    list(APPEND _ri_e2e_need ${RI_DASHBOARD_DIR}/${f})
  endforeach()
  add_test(NAME dashboard_e2e
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run-or-skip.sh ${_ri_e2e_need} --
                   ${RI_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e/dashboard.e2e.mjs
                   --railimpactd $<TARGET_FILE:railimpactd>
                   --dashboard ${CMAKE_SOURCE_DIR}/dashboard)
  # the network inventory page (dashboard/inventory.html) against /v1/inventories
  add_test(NAME dashboard_inventory_e2e
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run-or-skip.sh ${_ri_e2e_need} --
                   ${RI_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e/inventory.e2e.mjs
                   --railimpactd $<TARGET_FILE:railimpactd>
                   --dashboard ${CMAKE_SOURCE_DIR}/dashboard)
  # screenshots and artifacts in the build dir; RI_UPDATE_SCREENSHOTS=1 also refreshes
  # docs/screenshots/
  set_tests_properties(dashboard_e2e dashboard_inventory_e2e PROPERTIES
    TIMEOUT 480 LABELS dashboard RUN_SERIAL TRUE SKIP_RETURN_CODE 77
    ENVIRONMENT "RI_E2E_ARTIFACTS=${CMAKE_BINARY_DIR}/tests/e2e-artifacts")
elseif(RI_NODE)
  message(STATUS "dashboard_e2e: not registered (needs the railimpactd target)")
endif()
