# railimpactd — the HTTP/JSON service (libmicrohttpd). Needs the API layer.
if(NOT MHD_FOUND)
  message(WARNING "libmicrohttpd not found: railimpactd is not built")
  return()
endif()
if(NOT LIBCURL_FOUND OR NOT LIBCRYPTO_FOUND)
  message(FATAL_ERROR "railimpactd needs libcurl and libcrypto (completion callbacks): "
                      "scripts/setup-deps.sh installs libcurl4-openssl-dev and libssl-dev")
endif()
if(NOT TARGET railimpact_api)
  message(WARNING "railimpact_api not built yet: railimpactd is not built")
  return()
endif()

set(RID_OPENAPI ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json)
set(RID_OPENAPI_C ${CMAKE_CURRENT_BINARY_DIR}/openapi_embed.c)
add_custom_command(
  OUTPUT ${RID_OPENAPI_C}
  COMMAND ${CMAKE_COMMAND} -DIN=${RID_OPENAPI} -DOUT=${RID_OPENAPI_C} -P
          ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${RID_OPENAPI} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding openapi.json")

# The dashboard compiled in (served without --static-dir): its files and the npm files it
# loads, or a page naming what is missing when npm could not be had (dashboard/deps.cmake).
file(GLOB RID_DASHBOARD_FILES CONFIGURE_DEPENDS RELATIVE ${RI_DASHBOARD_DIR}
     ${RI_DASHBOARD_DIR}/*.html ${RI_DASHBOARD_DIR}/css/*.css ${RI_DASHBOARD_DIR}/js/*.js)
list(TRANSFORM RID_DASHBOARD_FILES PREPEND ${RI_DASHBOARD_DIR}/ OUTPUT_VARIABLE RID_DASHBOARD_DEPS)
# The inventory page's bundled example network, served at /examples/inventory/<file>.
file(GLOB RID_EXAMPLE_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_SOURCE_DIR}
     ${CMAKE_SOURCE_DIR}/examples/inventory/*.json ${CMAKE_SOURCE_DIR}/examples/inventory/*.csv)
list(TRANSFORM RID_EXAMPLE_FILES PREPEND ${CMAKE_SOURCE_DIR}/ OUTPUT_VARIABLE RID_EXAMPLE_DEPS)
set(RID_DASHBOARD_C ${CMAKE_CURRENT_BINARY_DIR}/dashboard_embed.c)
set(RID_MISSING ${CMAKE_CURRENT_SOURCE_DIR}/dashboard-missing.html.in)
add_custom_command(
  OUTPUT ${RID_DASHBOARD_C}
  COMMAND ${CMAKE_COMMAND} -DDASHBOARD=${RI_DASHBOARD_DIR} "-DFILES=${RID_DASHBOARD_FILES}"
          "-DNPM_FILES=${RI_DASHBOARD_NPM_FILES}" -DSTATUS=${RI_DASHBOARD_NPM_STATUS}
          -DMISSING=${RID_MISSING} -DEXTRA_DIR=${CMAKE_SOURCE_DIR} "-DEXTRA=${RID_EXAMPLE_FILES}"
          -DOUT=${RID_DASHBOARD_C} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${RID_DASHBOARD_DEPS} ${RID_EXAMPLE_DEPS} ${RI_DASHBOARD_NPM_STATUS} ${RID_MISSING}
          ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding the dashboard"
  VERBATIM)

# Everything but main.c is the static library railimpactd_objs, which the daemon and the
# in-process HTTP fuzz target (fuzz/fuzz_http.c, built by fuzz/CMakeLists.txt through this
# file) link.
file(GLOB RID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
list(REMOVE_ITEM RID_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.c)
if(NOT HIREDIS_FOUND)
  message(WARNING "hiredis not found: railimpactd is built without the Redis engine "
                  "(--queue redis://... is refused)")
  list(FILTER RID_SOURCES EXCLUDE REGEX "engine_redis\\.c$")
endif()
add_library(railimpactd_objs STATIC ${RID_SOURCES} ${RID_OPENAPI_C} ${RID_DASHBOARD_C})
if(TARGET dashboard_deps)
  add_dependencies(railimpactd_objs dashboard_deps)
endif()
target_include_directories(railimpactd_objs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(railimpactd_objs PUBLIC railimpact_api PkgConfig::MHD PkgConfig::JANSSON
                                              PkgConfig::LIBCURL PkgConfig::LIBCRYPTO
                                              Threads::Threads PRIVATE ri_warnings)
if(HIREDIS_FOUND)
  target_link_libraries(railimpactd_objs PUBLIC PkgConfig::HIREDIS)
  target_compile_definitions(railimpactd_objs PUBLIC RID_WITH_REDIS=1)
endif()
# The poison-case hook of the cluster tests (engine_redis.c): the sanitizer test build only
# (make test), never a release build.
option(RI_TEST_HOOKS "fault-injection hooks in railimpactd for tests/cluster" ${RI_SANITIZE})
if(RI_TEST_HOOKS)
  target_compile_definitions(railimpactd_objs PUBLIC RID_TEST_HOOKS=1)
endif()
# realpath() and sigtimedwait() need the X/Open extension level.
target_compile_definitions(railimpactd_objs PUBLIC _XOPEN_SOURCE=700)
add_executable(railimpactd ${CMAKE_CURRENT_SOURCE_DIR}/src/main.c)
target_link_libraries(railimpactd PRIVATE railimpactd_objs ri_warnings)

