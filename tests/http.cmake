# Black-box HTTP tests of railimpactd: every tests/http/test_*.c is a cmocka program that
# starts the real daemon on port 0 and talks libcurl to 127.0.0.1 (tests/http/http_harness.c).
if(RI_TESTS AND CMOCKA_FOUND AND TARGET railimpactd)
  find_package(CURL)
  if(NOT CURL_FOUND)
    message(WARNING "libcurl not found: HTTP tests are not built")
    return()
  endif()
  # http_receiver.c: the callback receiver (libmicrohttpd) and the HMAC the tests recompute
  add_library(ri_http_harness STATIC ${CMAKE_CURRENT_SOURCE_DIR}/http/http_harness.c
                                     ${CMAKE_CURRENT_SOURCE_DIR}/http/http_receiver.c)
  target_link_libraries(ri_http_harness PUBLIC CURL::libcurl PkgConfig::JANSSON PkgConfig::MHD
                                               PkgConfig::LIBCRYPTO Threads::Threads
                                        PRIVATE ri_warnings)
  target_compile_definitions(ri_http_harness PUBLIC RID_DAEMON_PATH="$<TARGET_FILE:railimpactd>")
  target_include_directories(ri_http_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/http)
  file(GLOB RI_HTTP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/http/test_*.c)
  foreach(src ${RI_HTTP_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE ri_http_harness PkgConfig::CMOCKA Threads::Threads
                                          ri_warnings)
    # POSIX + mkstemp/popen/fdopen
    target_compile_definitions(${name} PRIVATE _XOPEN_SOURCE=700
                               RI_TEST_DATA_DIR="${RI_TEST_DATA_DIR}"
                               RI_EXAMPLES_DIR="${CMAKE_SOURCE_DIR}/examples")
    if(TARGET railimpact_cli)
      target_compile_definitions(${name} PRIVATE RI_CLI_PATH="$<TARGET_FILE:railimpact_cli>")
      add_dependencies(${name} railimpact_cli)
    endif()
    add_dependencies(${name} railimpactd)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES TIMEOUT 300 LABELS http)
  endforeach()
endif()

# The load benchmark (tests/bench/bench_load.c, built with -DRI_BENCH=ON) talks libcurl.
if(TARGET bench_load)
  find_package(CURL REQUIRED)
  target_link_libraries(bench_load PRIVATE CURL::libcurl)
  target_compile_definitions(bench_load PRIVATE _XOPEN_SOURCE=700)
endif()

# The daemon path of the inventory benchmark (tests/bench/bench_inventory_http.c) talks libcurl.
if(TARGET bench_inventory_http)
  find_package(CURL REQUIRED)
  target_link_libraries(bench_inventory_http PRIVATE CURL::libcurl PkgConfig::JANSSON)
  target_compile_definitions(bench_inventory_http PRIVATE _XOPEN_SOURCE=700)
endif()
