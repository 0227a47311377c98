# server/embed.cmake — files compiled into railimpactd, run at build time in script mode.
#
#   cmake -DIN=<file> -DOUT=<file.c> -P embed.cmake
#       OUT defines rid_openapi_json[] (NUL-terminated) and rid_openapi_json_len from IN
#       (server/openapi.json; declared in server/src/openapi.h).
#   cmake -DDASHBOARD=<dir> -DFILES=<a;b> -DNPM_FILES=<c;d> -DSTATUS=<file>
#         -DMISSING=<page.html.in> [-DEXTRA_DIR=<dir> -DEXTRA=<e;f>] -DOUT=<file.c> -P embed.cmake
#       OUT defines rid_dashboard_assets[] (server/src/dashboard.h): FILES and NPM_FILES,
#       paths relative to DASHBOARD, and EXTRA, paths relative to EXTRA_DIR (the bundled
#       example network, examples/inventory/...), each served at /<path>. When an NPM_FILES
#       file is absent (npm missing or `npm ci` failed, see dashboard/deps.cmake), the one
#       asset is /index.html made from MISSING, which names what is missing and why (the
#       line in STATUS).
# OUT is rewritten only when its text changes, so an unchanged dashboard relinks nothing.

# Sets ${var} to "0x..,0x..,...0x00" (the bytes of text file f and a NUL, 12 per line) and
# ${var}_len to the byte count without the NUL.
function(ri_embed_bytes var f)
  file(READ ${f} hex HEX)
  string(LENGTH "${hex}" n)
  math(EXPR len "${n} / 2")
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," body "${hex}")
  string(REGEX REPLACE "((0x..,){12})" "\\1\n" body "${body}")
  set(${var} "${body}0x00" PARENT_SCOPE)
  set(${var}_len ${len} PARENT_SCOPE)
endfunction()

# Writes the text in variable ${var} to OUT unless OUT already holds it.
function(ri_embed_write var)
  set(text "${${var}}")
  if(EXISTS ${OUT})
    file(READ ${OUT} old)
    if(old STREQUAL text)
      return()
    endif()
  endif()
  file(WRITE ${OUT} "${text}")
endfunction()

if(DEFINED IN)
  ri_embed_bytes(b ${IN})
  string(CONCAT c "/* generated from server/openapi.json by server/embed.cmake; do not edit */\n"
         "#include \"openapi.h\"\n"
         "const char rid_openapi_json[] = {\n${b}};\n"
         "const size_t rid_openapi_json_len = ${b_len};\n")
  ri_embed_write(c)
  return()
endif()

set(missing "")
foreach(f ${NPM_FILES})
  if(NOT EXISTS ${DASHBOARD}/${f})
    list(APPEND missing ${f})
  endif()
endforeach()
set(files ${FILES} ${NPM_FILES} ${EXTRA})
if(missing)
  file(STRINGS ${STATUS} REASON LIMIT_COUNT 1)
  list(JOIN missing ", " MISSING_FILES)
  get_filename_component(page ${OUT} DIRECTORY)
  set(page ${page}/dashboard-missing.html)
  configure_file(${MISSING} ${page} @ONLY)
  set(files index.html)
endif()

set(arrays "")
set(table "")
set(i 0)
foreach(f ${files})
  list(FIND EXTRA "${f}" extra_at)
  if(missing)
    ri_embed_bytes(b ${page})
  elseif(NOT extra_at EQUAL -1)
    ri_embed_bytes(b ${EXTRA_DIR}/${f})
  else()
    ri_embed_bytes(b ${DASHBOARD}/${f})
  endif()
  string(APPEND arrays "static const char a${i}[] = {\n${b}};\n")
  string(APPEND table "    {\"/${f}\", a${i}, ${b_len}},\n")
  math(EXPR i "${i} + 1")
endforeach()
if(missing)
  set(note "without ${MISSING_FILES}")
  set(complete 0)
else()
  set(note "complete")
  set(complete 1)
endif()
string(CONCAT c "/* generated from dashboard/ by server/embed.cmake (${note}); do not edit */\n"
       "#include \"dashboard.h\"\n\n${arrays}\n"
       "const rid_asset rid_dashboard_assets[] = {\n${table}};\n"
       "const size_t rid_dashboard_n_assets = ${i};\n"
       "const int rid_dashboard_complete = ${complete};\n")
ri_embed_write(c)
