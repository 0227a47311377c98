# libFuzzer target fuzz/fuzz_request.c (ri_api_parse + the server's CSV renderer).
# - Main build with clang and -DRI_FUZZ=ON: the target is built here (target fuzz_request).
# - Otherwise (make test uses gcc): one ctest test configures fuzz/ with clang into
#   <build>/fuzz, replays fuzz/regression/* and fuzzes fuzz/corpus for 20 s.
if(NOT TARGET railimpact_api)
  return()
endif()
if(RI_FUZZ AND CMAKE_C_COMPILER_ID STREQUAL "Clang")
  add_executable(fuzz_request ${CMAKE_SOURCE_DIR}/fuzz/fuzz_request.c
                              ${CMAKE_SOURCE_DIR}/server/src/csv.c
                              ${CMAKE_SOURCE_DIR}/server/src/strbuf.c)
  target_include_directories(fuzz_request PRIVATE ${CMAKE_SOURCE_DIR}/server/src)
  target_compile_options(fuzz_request PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_request PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_request PRIVATE railimpact_api PkgConfig::JANSSON)
endif()
find_program(RI_CLANG NAMES clang clang-14)
if(RI_TESTS AND RI_CLANG)
  add_test(NAME fuzz_request
           COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}/fuzz
                   -DSECONDS=20 -P ${CMAKE_SOURCE_DIR}/fuzz/run_fuzz.cmake)
  set_tests_properties(fuzz_request PROPERTIES TIMEOUT 900 LABELS fuzz)
endif()
