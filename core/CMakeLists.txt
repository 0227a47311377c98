# librailimpact: numerics only (no JSON, no I/O, no threads of its own).
# Two builds of the same sources: the static `railimpact`, linked into the CLI, the daemon,
# the tests and the benchmarks (unchanged code generation: no -fPIC), and the shared
# `railimpact_shared` (librailimpact.so.<SOVERSION>, exporting only the ri_* API through
# packaging/librailimpact.map), which is what `cmake --install` installs with the public
# headers, railimpact.pc and the CMake package (see packaging/CMakeLists.txt).
# LAPACKE/LAPACK/BLAS. The programs (through `railimpact`) link Debian's static archives
# when RI_STATIC_LAPACK is ON (the default) and they exist: a process then carries only the
# routines it calls, side by side, instead of mapping liblapacke, liblapack, libblas and
# libgfortran and relocating their symbols at start. Issue 10: a fresh process's first
# request touches ~25 fewer code pages (dgeev/dgeevx's routines, spread over liblapack.so)
# and the CLI starts faster (figures in docs/server.md, "First request"). The shared
# librailimpact keeps the shared libraries (pkg-config lapacke, as railimpact.pc says).
option(RI_STATIC_LAPACK "link LAPACKE/LAPACK/BLAS/libgfortran statically into the programs" ON)
set(RI_LAPACK PkgConfig::LAPACKE)
set(RI_LAPACK_STATIC OFF)
if(RI_STATIC_LAPACK)
  find_library(RI_LAPACKE_A NAMES liblapacke.a)
  find_library(RI_LAPACK_A NAMES liblapack.a)
  find_library(RI_BLAS_A NAMES libblas.a)
  set(RI_RUNTIME_A "")
  foreach(lib libgfortran.a libquadmath.a) # the Fortran runtime LAPACK calls, from the compiler
    execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=${lib}
                    OUTPUT_VARIABLE a OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(IS_ABSOLUTE "${a}" AND EXISTS "${a}")
      list(APPEND RI_RUNTIME_A ${a})
    endif()
  endforeach()
  list(LENGTH RI_RUNTIME_A n_runtime)
  if(RI_LAPACKE_A AND RI_LAPACK_A AND RI_BLAS_A AND n_runtime EQUAL 2)
    set(RI_LAPACK ${RI_LAPACKE_A} ${RI_LAPACK_A} ${RI_BLAS_A} ${RI_RUNTIME_A} m)
    set(RI_LAPACK_STATIC ON)
  else()
    message(STATUS "RI_STATIC_LAPACK: static LAPACK archives or libgfortran.a not found "
                   "(liblapacke-dev, libgfortran-12-dev); linking the shared libraries")
  endif()
endif()
set(RI_LAPACK_STATIC ${RI_LAPACK_STATIC} PARENT_SCOPE) # tests/build.cmake checks the programs

file(GLOB RI_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(railimpact STATIC ${RI_CORE_SOURCES})
target_include_directories(railimpact PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(railimpact SYSTEM PUBLIC ${LAPACKE_INCLUDE_DIRS})
target_link_libraries(railimpact PUBLIC ${RI_LAPACK} PkgConfig::FFTW3
                      Threads::Threads m PRIVATE ri_warnings)

set(RI_LIB_MAP ${CMAKE_SOURCE_DIR}/packaging/librailimpact.map)
add_library(railimpact_shared SHARED ${RI_CORE_SOURCES})
set_target_properties(railimpact_shared PROPERTIES
  OUTPUT_NAME railimpact EXPORT_NAME railimpact
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  LINK_DEPENDS ${RI_LIB_MAP}
  EXPORT_COMPILE_COMMANDS OFF) # the same sources as `railimpact`: lint them once
target_include_directories(railimpact_shared
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_options(railimpact_shared PRIVATE -Wl,--version-script=${RI_LIB_MAP})
if(NOT RI_SANITIZE) # clang leaves the sanitizer runtime to the executable
  target_link_options(railimpact_shared PRIVATE -Wl,--no-undefined)
endif()
target_link_libraries(railimpact_shared PRIVATE PkgConfig::LAPACKE PkgConfig::FFTW3
                      Threads::Threads m ri_warnings)
