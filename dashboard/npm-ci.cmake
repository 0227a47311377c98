# dashboard/npm-ci.cmake — `npm ci` in DIR, run at build time by dashboard/deps.cmake:
#   cmake -DNPM=<npm> -DDIR=<dashboard> -DSTATUS=<file> -DLOG=<file> -P npm-ci.cmake
# Never fails the build: npm's output goes to LOG; on failure one line says so. STATUS gets
# one line, "ok <hash of package-lock.json>" or why it failed, written only when it changes.
execute_process(
  COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error --fetch-retries=1
          --fetch-retry-mintimeout=1000 --fetch-retry-maxtimeout=4000
  WORKING_DIRECTORY ${DIR}
  OUTPUT_FILE ${LOG}
  ERROR_FILE ${LOG}
  RESULT_VARIABLE rc)
if(rc EQUAL 0)
  file(SHA256 ${DIR}/package-lock.json lock)
  set(line "ok ${lock}")
else()
  set(code "exit ${rc}")
  file(STRINGS ${LOG} codes REGEX "^npm (error|ERR!) code ")
  if(codes)
    list(GET codes 0 code)
    string(REGEX REPLACE "^npm (error|ERR!) code " "" code "${code}")
  endif()
  set(line "npm ci failed when railimpactd was built (npm error code ${code})")
  message(STATUS "dashboard: ${line}: building without the dashboard's plots (log: ${LOG})")
endif()
if(EXISTS ${STATUS})
  file(READ ${STATUS} old)
endif()
if(NOT old STREQUAL "${line}\n")
  file(WRITE ${STATUS} "${line}\n")
endif()
