# dashboard/deps.cmake — installs the dashboard's npm packages (uPlot for the page,
# playwright-core for tests/e2e) from package-lock.json with `npm ci`, into
# dashboard/node_modules (git-ignored), which railimpactd serves with --static-dir dashboard.
# Included by tests/e2e.cmake; may also be included from the top CMakeLists.txt.
# Re-runs only when package.json or package-lock.json change.
if(NOT TARGET dashboard_deps)
  find_program(RI_NPM npm)
  set(RI_DASHBOARD_DIR ${CMAKE_SOURCE_DIR}/dashboard)
  if(RI_NPM)
    set(RI_DASHBOARD_STAMP ${RI_DASHBOARD_DIR}/node_modules/.package-lock.json)
    add_custom_command(
      OUTPUT ${RI_DASHBOARD_STAMP}
      COMMAND ${RI_NPM} ci --no-audit --no-fund --loglevel=error
      COMMAND ${CMAKE_COMMAND} -E touch ${RI_DASHBOARD_STAMP}
      WORKING_DIRECTORY ${RI_DASHBOARD_DIR}
      DEPENDS ${RI_DASHBOARD_DIR}/package.json ${RI_DASHBOARD_DIR}/package-lock.json
      COMMENT "dashboard: npm ci (uPlot, playwright-core)"
      VERBATIM)
    add_custom_target(dashboard_deps ALL DEPENDS ${RI_DASHBOARD_STAMP})
  else()
    message(STATUS "dashboard: npm not found; the dashboard's plots need `npm ci` in dashboard/")
  endif()
endif()
