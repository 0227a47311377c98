# libFuzzer targets (fuzz/CMakeLists.txt): fuzz_request (ri_api_parse), fuzz_csv (the CSV
# renderer), fuzz_http (raw requests to the daemon in process).
# - Main build with clang and -DRI_FUZZ=ON: fuzz_request is also built here.
# - ctest (make test uses gcc): fuzz_build configures and builds fuzz/ with clang into
#   <build>/fuzz (a fixture); then each target fuzzes its corpus for a bounded time (20, 15
#   and 20 s; fuzz_request first replays fuzz/regression/*).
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
  set(fuzz_run ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}/fuzz)
  add_test(NAME fuzz_build COMMAND ${fuzz_run} -DMODE=build -P ${CMAKE_SOURCE_DIR}/fuzz/run_fuzz.cmake)
  set_tests_properties(fuzz_build PROPERTIES TIMEOUT 900 LABELS fuzz FIXTURES_SETUP fuzz_bins)
  # target, corpus, dictionary, seconds, max input length, extra libFuzzer flags
  set(RI_FUZZ_RUNS
      "fuzz_request\;corpus\;request.dict\;20\;8192\;"
      "fuzz_csv\;csv_corpus\;result.dict\;15\;65536\;"
      "fuzz_http\;http_corpus\;http.dict\;20\;16384\;-detect_leaks=0")
  foreach(run ${RI_FUZZ_RUNS})
    list(GET run 0 target)
    list(GET run 1 corpus)
    list(GET run 2 dict)
    list(GET run 3 seconds)
    list(GET run 4 max_len)
    list(GET run 5 extra)
    add_test(NAME ${target}
             COMMAND ${fuzz_run} -DFUZZER=${target} -DCORPUS=${corpus} -DDICT=${dict}
                     -DSECONDS=${seconds} -DMAX_LEN=${max_len} -DEXTRA=${extra}
                     -P ${CMAKE_SOURCE_DIR}/fuzz/run_fuzz.cmake)
    set_tests_properties(${target} PROPERTIES TIMEOUT 300 LABELS fuzz FIXTURES_REQUIRED fuzz_bins)
  endforeach()
endif()
