cmake_minimum_required(VERSION 3.25)
project(railimpact VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RI_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(RI_TESTS "Build the test suite" ON)
option(RI_BENCH "Build the benchmarks" OFF)
option(RI_FUZZ "Build libFuzzer targets (needs clang)" OFF)

add_compile_definitions(_POSIX_C_SOURCE=200809L RI_VERSION="${PROJECT_VERSION}")

# Warnings are applied per target through this interface library.
add_library(ri_warnings INTERFACE)
target_compile_options(ri_warnings INTERFACE -Wall -Wextra -Werror -Wshadow
                       -Wstrict-prototypes -Wmissing-prototypes)

# RI_SANITIZE_FLAGS: also given to the programs tests/install builds against this build.
set(RI_SANITIZE_FLAGS "")
if(RI_SANITIZE)
  set(RI_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                        -fno-sanitize-recover=all)
  add_compile_options(${RI_SANITIZE_FLAGS})
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(MHD IMPORTED_TARGET libmicrohttpd)
# railimpactd's completion callbacks: libcurl (client) and libcrypto (HMAC-SHA256).
pkg_check_modules(LIBCURL IMPORTED_TARGET libcurl)
pkg_check_modules(LIBCRYPTO IMPORTED_TARGET libcrypto)
# Optional: the Redis Streams job engine of railimpactd (--queue redis://...).
pkg_check_modules(HIREDIS IMPORTED_TARGET hiredis)

# The dashboard's npm packages (uPlot), from its lock file; optional (railimpactd embeds
# the dashboard, or a page saying what is missing).
include(${CMAKE_CURRENT_SOURCE_DIR}/dashboard/deps.cmake)

add_subdirectory(core)
add_subdirectory(api)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()

# cmake --install: library, headers, pkg-config, CMake package, CLI, daemon, man pages,
# systemd unit; CPack DEB (make deb).
add_subdirectory(packaging)

if(RI_TESTS OR RI_BENCH)
  enable_testing()
  add_subdirectory(tests)
endif()
