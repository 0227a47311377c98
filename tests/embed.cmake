# tests/embed.cmake — dashboard_embed_missing: when the npm files of the page are absent
# (npm missing, or `npm ci` failed), server/embed.cmake compiles in one /index.html that
# names the missing files and the reason from the npm status file. The test runs this file
# in script mode: it writes a status line, embeds with a missing npm file, compiles the
# generated C with a small printer and checks what the page says (and that nothing else
# is embedded).
if(NOT CMAKE_SCRIPT_MODE_FILE)
  if(RI_TESTS AND TARGET railimpactd)
    add_test(NAME dashboard_embed_missing
             COMMAND ${CMAKE_COMMAND} -DCC=${CMAKE_C_COMPILER} -DSRC=${CMAKE_SOURCE_DIR}
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/embed_missing -P
                     ${CMAKE_CURRENT_LIST_FILE})
    set_tests_properties(dashboard_embed_missing PROPERTIES TIMEOUT 60)
  endif()
  return()
endif()

file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
set(reason "npm ci failed when railimpactd was built (ENOTFOUND: test reason 4711)")
file(WRITE ${WORK}/status "${reason}\n")
execute_process(
  COMMAND ${CMAKE_COMMAND} -DDASHBOARD=${SRC}/dashboard "-DFILES=index.html;js/app.js"
          "-DNPM_FILES=node_modules/no-such-package/dist/x.js" -DSTATUS=${WORK}/status
          -DMISSING=${SRC}/server/dashboard-missing.html.in -DOUT=${WORK}/embed.c -P
          ${SRC}/server/embed.cmake
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "embed.cmake failed (${rc})")
endif()
file(WRITE ${WORK}/print.c
     "#include <stdio.h>\n#include \"dashboard.h\"\n"
     "int main(void) {\n"
     "    printf(\"%zu %d %s\\n\", rid_dashboard_n_assets, rid_dashboard_complete,\n"
     "           rid_dashboard_assets[0].path);\n"
     "    fwrite(rid_dashboard_assets[0].data, 1, rid_dashboard_assets[0].len, stdout);\n"
     "    return 0;\n}\n")
execute_process(COMMAND ${CC} -std=c11 -I${SRC}/server/src ${WORK}/print.c ${WORK}/embed.c
                        -o ${WORK}/print RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the generated C does not compile (${rc})")
endif()
execute_process(COMMAND ${WORK}/print OUTPUT_VARIABLE out RESULT_VARIABLE rc)
foreach(want "1 0 /index.html\n" "the dashboard is missing"
        "node_modules/no-such-package/dist/x.js" "${reason}" "/openapi.json")
  string(FIND "${out}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the embedded page lacks '${want}':\n${out}")
  endif()
endforeach()
message(STATUS "dashboard_embed_missing: the page names the missing file and the reason")
