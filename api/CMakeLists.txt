# The JSON contract (jansson) and the `railimpact` CLI.
file(GLOB RI_API_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
if(RI_API_SOURCES)
  add_library(railimpact_api STATIC ${RI_API_SOURCES})
  target_include_directories(railimpact_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                            PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(railimpact_api PUBLIC railimpact PkgConfig::JANSSON Threads::Threads
                                       PRIVATE ri_warnings)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.c)
    file(GLOB RI_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.c)
    add_executable(railimpact_cli ${RI_CLI_SOURCES})
    set_target_properties(railimpact_cli PROPERTIES OUTPUT_NAME railimpact)
    target_link_libraries(railimpact_cli PRIVATE railimpact_api ri_warnings)
  endif()
endif()
