# Every tests/unit/test_<name>.c is one cmocka program and one ctest test.
# Tests that need the API layer link it when it exists.
pkg_check_modules(CMOCKA IMPORTED_TARGET cmocka)
set(RI_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR})

if(RI_TESTS AND CMOCKA_FOUND)
  file(GLOB RI_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c)
  foreach(src ${RI_UNIT_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE railimpact PkgConfig::CMOCKA ri_warnings)
    if(TARGET railimpact_api)
      target_link_libraries(${name} PRIVATE railimpact_api)
    endif()
    target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
    target_compile_definitions(${name} PRIVATE RI_TEST_DATA_DIR="${RI_TEST_DATA_DIR}"
                               RI_BINARY_DIR="${CMAKE_BINARY_DIR}")
    add_test(NAME ${name} COMMAND ${name})
  endforeach()
endif()

if(RI_BENCH)
  file(GLOB RI_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.c)
  foreach(src ${RI_BENCHES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/bench)
    target_link_libraries(${name} PRIVATE railimpact ri_warnings)
    if(TARGET railimpact_api)
      target_link_libraries(${name} PRIVATE railimpact_api)
    endif()
  endforeach()
endif()

# Further test registrations (CLI cases, HTTP black-box tests, fuzz replay), one file
# per area, each owned by its area: tests/<area>.cmake.
file(GLOB RI_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(f ${RI_TEST_CMAKE})
  include(${f})
endforeach()
