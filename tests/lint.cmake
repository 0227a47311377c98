# tests/lint.cmake — style gates as ctest tests (label "lint"):
#   lint_clang_format  every C source/header under RI_LINT_FORMAT_DIRS is clang-format
#                      clean (.clang-format at the top; clang-format --dry-run --Werror);
#   lint_clang_tidy    clang-tidy (.clang-tidy at the top) reports nothing on the sources of
#                      RI_LINT_TIDY_DIRS, using this build's compile_commands.json.
# Included by tests/CMakeLists.txt. The tests run this same file in script mode
# (cmake -P), so the file lists are globbed when the test runs: new files are checked
# without re-configuring. Measured on the 2-core team machine (shared): lint_clang_format
# 0.6-1.2 s; lint_clang_tidy (2 instances) 11-14 s over the 23 core/ and api/ sources,
# 18-22 s with server/src and tests/http (39 sources: +5 s for server/src, +2-3 s for
# tests/http).

# Directories (relative to the source tree) whose *.c / *.h must be clang-format clean.
set(RI_LINT_FORMAT_DIRS core api server tests fuzz docs)
# Files exempt from the format gate (relative paths). None: the generated
# core/src/cnossos_tables.c is emitted clang-format clean (its tables are fenced with
# clang-format off/on by scripts/gen_cnossos_tables.py).
set(RI_LINT_FORMAT_EXCLUDE "")
# Directories whose translation units (as listed in compile_commands.json) clang-tidy
# checks; their headers are checked through HeaderFilterRegex of .clang-tidy.
set(RI_LINT_TIDY_DIRS core api server/src tests/http tests/cluster)

# ---------------------------------------------------------------- script mode (ctest)
if(CMAKE_SCRIPT_MODE_FILE)
  function(ri_lint_sources out dirs exts)
    set(files "")
    foreach(d ${dirs})
      foreach(e ${exts})
        file(GLOB_RECURSE found LIST_DIRECTORIES false "${RI_SRC}/${d}/*.${e}")
        list(APPEND files ${found})
      endforeach()
    endforeach()
    list(FILTER files EXCLUDE REGEX "/(node_modules|build[^/]*)/")
    foreach(x ${RI_LINT_FORMAT_EXCLUDE})
      list(REMOVE_ITEM files "${RI_SRC}/${x}")
    endforeach()
    list(SORT files)
    set(${out} ${files} PARENT_SCOPE)
  endfunction()

  if(RI_LINT_MODE STREQUAL "format")
    ri_lint_sources(files "${RI_LINT_FORMAT_DIRS}" "c;h")
    list(LENGTH files n)
    execute_process(COMMAND ${RI_TOOL} --dry-run --Werror --style=file ${files}
                    WORKING_DIRECTORY ${RI_SRC} RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "clang-format: files above are not formatted "
                          "(fix: clang-format -i <file>)")
    endif()
    message(STATUS "clang-format: ${n} files clean")
  elseif(RI_LINT_MODE STREQUAL "tidy")
    # Translation units of the build under the tidy directories.
    file(READ "${RI_BIN}/compile_commands.json" db)
    string(REGEX MATCHALL "\"file\": \"[^\"]+\"" entries "${db}")
    set(files "")
    foreach(e ${entries})
      string(REGEX REPLACE "^\"file\": \"(.*)\"$" "\\1" f "${e}")
      foreach(d ${RI_LINT_TIDY_DIRS})
        if(f MATCHES "^${RI_SRC}/${d}/.*\\.c$")
          list(APPEND files ${f})
        endif()
      endforeach()
    endforeach()
    list(REMOVE_DUPLICATES files)
    list(LENGTH files n)
    if(n EQUAL 0)
      message(FATAL_ERROR "clang-tidy: no sources of ${RI_LINT_TIDY_DIRS} in "
                          "${RI_BIN}/compile_commands.json")
    endif()
    if(RI_RUNNER)
      # run-clang-tidy: 2 parallel instances; it takes a regex of files, not a list.
      string(REPLACE ";" "|" dirs "${RI_LINT_TIDY_DIRS}")
      execute_process(COMMAND ${RI_RUNNER} -clang-tidy-binary ${RI_TOOL} -p ${RI_BIN} -quiet
                              -j 2 "^${RI_SRC}/(${dirs})/.*\\.c$"
                      RESULT_VARIABLE rc OUTPUT_VARIABLE log ERROR_VARIABLE err)
    else()
      # One process per file, as run-clang-tidy does: a clang-tidy 14 process given several
      # files reports clang-analyzer-valist.Uninitialized on va_lists that va_start did
      # initialise (server/src/respond.c, strbuf.c; each file alone is clean).
      set(rc 0)
      set(log "")
      set(err "")
      foreach(f ${files})
        execute_process(COMMAND ${RI_TOOL} -p ${RI_BIN} --quiet ${f}
                        RESULT_VARIABLE rc1 OUTPUT_VARIABLE log1 ERROR_VARIABLE err1)
        string(APPEND log "${log1}")
        string(APPEND err "${err1}")
        if(NOT rc1 EQUAL 0)
          set(rc ${rc1})
        endif()
      endforeach()
    endif()
    string(ASCII 27 esc) # run-clang-tidy forces colours
    string(REGEX REPLACE "${esc}\\[[0-9;]*m" "" log "${log}")
    string(REGEX MATCHALL "[^\n]*(warning|error): [^\n]*" findings "${log}")
    list(LENGTH findings nf)
    if(nf GREATER 0 OR NOT rc EQUAL 0)
      message("${log}")
      message("${err}")
      message(FATAL_ERROR "clang-tidy: ${nf} finding(s) in ${n} sources (exit ${rc})")
    endif()
    string(REPLACE ";" ", " dir_list "${RI_LINT_TIDY_DIRS}")
    message(STATUS "clang-tidy: ${n} sources of ${dir_list} clean")
  endif()
  return()
endif()

# ---------------------------------------------------------------- registration
find_program(RI_CLANG_FORMAT NAMES clang-format-14 clang-format)
find_program(RI_CLANG_TIDY NAMES clang-tidy-14 clang-tidy)
find_program(RI_RUN_CLANG_TIDY NAMES run-clang-tidy-14 run-clang-tidy)

if(RI_CLANG_FORMAT)
  add_test(NAME lint_clang_format
           COMMAND ${CMAKE_COMMAND} -DRI_LINT_MODE=format -DRI_TOOL=${RI_CLANG_FORMAT}
                   -DRI_SRC=${CMAKE_SOURCE_DIR} -P ${CMAKE_CURRENT_LIST_FILE})
  set_tests_properties(lint_clang_format PROPERTIES LABELS lint)
else()
  message(STATUS "lint: clang-format not found, lint_clang_format not registered")
endif()

if(RI_CLANG_TIDY AND CMAKE_EXPORT_COMPILE_COMMANDS)
  set(runner "")
  if(RI_RUN_CLANG_TIDY)
    set(runner ${RI_RUN_CLANG_TIDY})
  endif()
  add_test(NAME lint_clang_tidy
           COMMAND ${CMAKE_COMMAND} -DRI_LINT_MODE=tidy -DRI_TOOL=${RI_CLANG_TIDY}
                   -DRI_RUNNER=${runner} -DRI_SRC=${CMAKE_SOURCE_DIR}
                   -DRI_BIN=${CMAKE_BINARY_DIR} -P ${CMAKE_CURRENT_LIST_FILE})
  # Two clang-tidy instances: ctest -j should not start other tests beside it. 600 s: about
  # 60 s on an idle 2-core machine, over 300 s seen when the machine is shared.
  set_tests_properties(lint_clang_tidy PROPERTIES LABELS lint PROCESSORS 2 TIMEOUT 600)
else()
  message(STATUS "lint: clang-tidy not found (or no compile_commands.json), "
                 "lint_clang_tidy not registered")
endif()
