# dashboard/deps.cmake — the dashboard's npm packages (uPlot for the page, playwright-core
# for tests/e2e), installed from package-lock.json with `npm ci` into dashboard/node_modules
# (git-ignored) by dashboard/npm-ci.cmake. Optional: the C library, the CLI and the daemon
# configure, build and test without npm or the registry. Where npm is missing (at
# configure time) or `npm ci` fails (at build time, log in the build dir) the build says so
# in one line and goes on; railimpactd then embeds a page naming what is missing
# (server/embed.cmake) and tests/e2e skips. A failed `npm ci` is tried again at the next
# build (it gives up after one quick retry, ~5 s offline).
# Included from the top CMakeLists.txt before server/ (and again by tests/e2e.cmake). Sets
#   RI_DASHBOARD_DIR        dashboard/ in the source tree
#   RI_DASHBOARD_NPM_FILES  the files of node_modules the page loads (embedded by railimpactd)
#   RI_DASHBOARD_NPM_STATUS a file whose one line says how npm went (rewritten only when it
#                           changes; the embedding depends on it)
# and the target dashboard_deps when npm is found.
if(NOT DEFINED RI_DASHBOARD_NPM_STATUS)
  set(RI_DASHBOARD_DIR ${CMAKE_SOURCE_DIR}/dashboard)
  set(RI_DASHBOARD_NPM_FILES node_modules/uplot/dist/uPlot.esm.js
                             node_modules/uplot/dist/uPlot.min.css)
  set(RI_DASHBOARD_NPM_STATUS ${CMAKE_BINARY_DIR}/dashboard-npm.status)
  find_program(RI_NPM npm)
  if(RI_NPM)
    if(NOT EXISTS ${RI_DASHBOARD_NPM_STATUS})
      file(WRITE ${RI_DASHBOARD_NPM_STATUS} "npm ci has not run yet in this build\n")
    endif()
    # npm writes node_modules/.package-lock.json only when `npm ci` succeeds: until then the
    # command runs at every build.
    set(stamp ${RI_DASHBOARD_DIR}/node_modules/.package-lock.json)
    add_custom_command(
      OUTPUT ${stamp}
      BYPRODUCTS ${RI_DASHBOARD_NPM_STATUS}
      COMMAND ${CMAKE_COMMAND} -DNPM=${RI_NPM} -DDIR=${RI_DASHBOARD_DIR}
              -DSTATUS=${RI_DASHBOARD_NPM_STATUS} -DLOG=${CMAKE_BINARY_DIR}/dashboard-npm.log
              -P ${RI_DASHBOARD_DIR}/npm-ci.cmake
      DEPENDS ${RI_DASHBOARD_DIR}/package.json ${RI_DASHBOARD_DIR}/package-lock.json
              ${RI_DASHBOARD_DIR}/npm-ci.cmake
      COMMENT "dashboard: npm ci (uPlot, playwright-core)"
      VERBATIM)
    add_custom_target(dashboard_deps ALL DEPENDS ${stamp})
  else()
    file(WRITE ${RI_DASHBOARD_NPM_STATUS}
         "npm was not found when railimpactd was built (apt-get install npm, then rebuild)\n")
    message(STATUS "dashboard: npm not found: railimpactd is built without the dashboard's "
                   "plots (uPlot) and says so at /; apt-get install npm, then rebuild")
  endif()
endif()
