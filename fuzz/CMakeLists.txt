# Standalone clang build of the libFuzzer target fuzz_request (ri_api_parse + the server's
# CSV renderer), used by tests/fuzz.cmake when the main build uses gcc:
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
add_executable(fuzz_request ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_request.c
                            ${RI_ROOT}/server/src/csv.c ${RI_ROOT}/server/src/strbuf.c)
target_include_directories(fuzz_request PRIVATE ${RI_ROOT}/server/src)
target_link_libraries(fuzz_request PRIVATE railimpact_api PkgConfig::JANSSON)
target_link_options(fuzz_request PRIVATE -fsanitize=fuzzer)
