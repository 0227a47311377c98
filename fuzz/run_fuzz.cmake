# ctest driver (tests/fuzz.cmake): configure + build fuzz/ with clang into BUILD, replay
# fuzz/regression/* once each, then fuzz for SECONDS seconds from fuzz/corpus (new inputs go
# to BUILD/corpus, the checked-in corpus is only read). Fails on any crash, leak or timeout.
#   cmake -DSRC=<repo> -DBUILD=<dir> -DSECONDS=20 -P fuzz/run_fuzz.cmake
find_program(CLANG NAMES clang clang-14 REQUIRED)
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SRC}/fuzz -B ${BUILD} -DCMAKE_C_COMPILER=${CLANG}
                        -DCMAKE_BUILD_TYPE=RelWithDebInfo
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "configuring fuzz/ with clang failed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${BUILD} -j2 --target fuzz_request
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building fuzz_request failed")
endif()
set(fuzzer ${BUILD}/fuzz_request)
file(GLOB regressions ${SRC}/fuzz/regression/*)
list(FILTER regressions EXCLUDE REGEX "README")
if(regressions)
  execute_process(COMMAND ${fuzzer} -timeout=20 ${regressions} RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "a regression input fails again")
  endif()
endif()
file(MAKE_DIRECTORY ${BUILD}/corpus)
if(NOT SECONDS)
  set(SECONDS 20)
endif()
execute_process(COMMAND ${fuzzer} -max_total_time=${SECONDS} -runs=2000000 -timeout=10
                        -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1
                        -dict=${SRC}/fuzz/request.dict
                        ${BUILD}/corpus ${SRC}/fuzz/corpus
                WORKING_DIRECTORY ${BUILD} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "fuzz_request found a failure (crash-*/leak-*/timeout-* in ${BUILD}); "
                      "minimise it and add it to fuzz/regression/")
endif()
