# librailimpact: numerics only (no JSON, no I/O, no threads of its own).
file(GLOB RI_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(railimpact STATIC ${RI_CORE_SOURCES})
target_include_directories(railimpact PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(railimpact PUBLIC PkgConfig::LAPACKE PkgConfig::FFTW3
                      Threads::Threads m PRIVATE ri_warnings)
