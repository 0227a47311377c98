# tests/radiation.cmake — the generated CNOSSOS tables agree with their CSVs
# (core/src/cnossos_tables.c is committed; the build itself never runs Python).
find_package(Python3 COMPONENTS Interpreter QUIET)
if(RI_TESTS AND Python3_Interpreter_FOUND)
  add_test(NAME cnossos_tables_up_to_date
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/gen_cnossos_tables.py --check)
endif()
