# ctest driver (tests/fuzz.cmake), two modes:
#   cmake -DSRC=<repo> -DBUILD=<dir> -DMODE=build -P fuzz/run_fuzz.cmake
#     configure + build the fuzz targets with clang into BUILD (the fuzz_build fixture)
#   cmake -DSRC=<repo> -DBUILD=<dir> -DFUZZER=fuzz_csv -DCORPUS=csv_corpus -DDICT=result.dict
#         -DSECONDS=15 [-DMAX_LEN=65536] [-DEXTRA=...] -P fuzz/run_fuzz.cmake
#     replay fuzz/regression/* once each (fuzz_request only), then fuzz for SECONDS seconds
#     from fuzz/CORPUS (new inputs go to BUILD/FUZZER.corpus, the checked-in corpus is only
#     read). Fails on any crash, leak or timeout.
find_program(CLANG NAMES clang clang-14 REQUIRED)
if(MODE STREQUAL "build")
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SRC}/fuzz -B ${BUILD} -DCMAKE_C_COMPILER=${CLANG}
                          -DCMAKE_BUILD_TYPE=RelWithDebInfo
                  RESULT_VARIABLE rc OUTPUT_QUIET)
  if(rc)
    message(FATAL_ERROR "configuring fuzz/ with clang failed")
  endif()
  # the fuzz targets only (the projects added from ../ have targets the fuzzers do not need)
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${BUILD} -j2 --target fuzz_request fuzz_csv
                          fuzz_http RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "building the fuzz targets failed")
  endif()
  return()
endif()
set(fuzzer ${BUILD}/${FUZZER})
if(NOT EXISTS ${fuzzer})
  message(FATAL_ERROR "${fuzzer} was not built (fuzz_build)")
endif()
if(FUZZER STREQUAL "fuzz_request")
  file(GLOB regressions ${SRC}/fuzz/regression/*)
  list(FILTER regressions EXCLUDE REGEX "README")
  if(regressions)
    execute_process(COMMAND ${fuzzer} -timeout=20 ${regressions} RESULT_VARIABLE rc)
    if(rc)
      message(FATAL_ERROR "a regression input fails again")
    endif()
  endif()
endif()
file(MAKE_DIRECTORY ${BUILD}/${FUZZER}.corpus)
if(NOT SECONDS)
  set(SECONDS 20)
endif()
if(NOT MAX_LEN)
  set(MAX_LEN 8192)
endif()
separate_arguments(extra UNIX_COMMAND "${EXTRA}")
execute_process(COMMAND ${fuzzer} -max_total_time=${SECONDS} -runs=2000000 -timeout=30
                        -rss_limit_mb=2048 -max_len=${MAX_LEN} -print_final_stats=1
                        -dict=${SRC}/fuzz/${DICT} ${extra}
                        ${BUILD}/${FUZZER}.corpus ${SRC}/fuzz/${CORPUS}
                WORKING_DIRECTORY ${BUILD} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "${FUZZER} found a failure (crash-*/leak-*/timeout-* in ${BUILD}); "
                      "minimise it and add it to fuzz/regression/")
endif()
