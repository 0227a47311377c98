# Standalone clang build of the libFuzzer targets, used by tests/fuzz.cmake when the main
# build uses gcc:
#   fuzz_request  ri_api_parse (+ the CSV renderer on JSON input)   corpus/, request.dict
#   fuzz_csv      the CSV renderer, every table of a result          csv_corpus/, result.dict
#   fuzz_http     raw requests to the daemon, in process             http_corpus/, http.dict
#   cmake -S fuzz -B build/fuzz -DCMAKE_C_COMPILER=clang && cmake --build build/fuzz
# Library code gets -fsanitize=fuzzer-no-link,address,undefined; the target links the
# libFuzzer driver (Debian: libclang-rt-14-dev).
cmake_minimum_required(VERSION 3.25)
project(railimpact_fuzz LANGUAGES C)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_EXTENSIONS OFF)
set(RI_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "fuzz/ needs clang (-DCMAKE_C_COMPILER=clang)")
endif()
add_compile_definitions(_POSIX_C_SOURCE=200809L RI_VERSION="fuzz")
add_compile_options(-g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
                    -fno-sanitize-recover=undefined)
add_link_options(-fsanitize=address,undefined)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
add_library(ri_warnings INTERFACE) # the main build enforces the warnings (gcc)
add_subdirectory(${RI_ROOT}/core core)
add_subdirectory(${RI_ROOT}/api api)
pkg_check_modules(MHD IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(LIBCURL IMPORTED_TARGET libcurl) # railimpactd's completion callbacks
pkg_check_modules(LIBCRYPTO IMPORTED_TARGET libcrypto)
if(MHD_FOUND)
  # the compiled-in dashboard without npm (dashboard/deps.cmake is not run here): the page
  # files only, the uPlot files reported missing
  set(RI_DASHBOARD_DIR ${RI_ROOT}/dashboard)
  set(RI_DASHBOARD_NPM_FILES node_modules/uplot/dist/uPlot.esm.js)
  set(RI_DASHBOARD_NPM_STATUS ${CMAKE_BINARY_DIR}/dashboard-npm.status)
  file(WRITE ${RI_DASHBOARD_NPM_STATUS} "the fuzz build does not run npm\n")
  add_subdirectory(${RI_ROOT}/server server) # railimpactd_objs: the daemon without main.c
endif()
add_executable(fuzz_request ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_request.c
                            ${RI_ROOT}/server/src/csv.c ${RI_ROOT}/server/src/strbuf.c)
target_include_directories(fuzz_request PRIVATE ${RI_ROOT}/server/src)
target_link_libraries(fuzz_request PRIVATE railimpact_api PkgConfig::JANSSON)
target_link_options(fuzz_request PRIVATE -fsanitize=fuzzer)
add_executable(fuzz_csv ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_csv.c ${RI_ROOT}/server/src/csv.c
                        ${RI_ROOT}/server/src/strbuf.c)
target_include_directories(fuzz_csv PRIVATE ${RI_ROOT}/server/src)
target_link_libraries(fuzz_csv PRIVATE PkgConfig::JANSSON)
target_link_options(fuzz_csv PRIVATE -fsanitize=fuzzer)
if(TARGET railimpactd_objs)
  add_executable(fuzz_http ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_http.c)
  target_link_libraries(fuzz_http PRIVATE railimpactd_objs)
  target_link_options(fuzz_http PRIVATE -fsanitize=fuzzer)
endif()
