# librailimpact: numerics only (no JSON, no I/O, no threads of its own).
# Two builds of the same sources: the static `railimpact`, linked into the CLI, the daemon,
# the tests and the benchmarks (unchanged code generation: no -fPIC), and the shared
# `railimpact_shared` (librailimpact.so.<SOVERSION>, exporting only the ri_* API through
# packaging/librailimpact.map), which is what `cmake --install` installs with the public
# headers, railimpact.pc and the CMake package (see packaging/CMakeLists.txt).
file(GLOB RI_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(railimpact STATIC ${RI_CORE_SOURCES})
target_include_directories(railimpact PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(railimpact PUBLIC PkgConfig::LAPACKE PkgConfig::FFTW3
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
