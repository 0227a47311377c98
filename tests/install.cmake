# tests/install.cmake — install_prefix: tests/install/run.sh installs this build into a
# temporary prefix and builds, links and runs against it (pkg-config and find_package
# consumers, man pages against --help, the docs/api.md CLI example, the installed daemon's
# dashboard). The consumers are built with this build's compiler and sanitizer flags.
if(RI_TESTS AND TARGET railimpactd AND TARGET railimpact_cli)
  list(JOIN RI_SANITIZE_FLAGS " " _ri_flags)
  add_test(NAME install_prefix
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/run.sh ${CMAKE_BINARY_DIR}
                   ${CMAKE_SOURCE_DIR} ${CMAKE_C_COMPILER} "${_ri_flags}")
  set_tests_properties(install_prefix PROPERTIES TIMEOUT 240 LABELS install)
endif()

# docker_deps: the image's runtime packages cover the binaries' shared libraries.
if(RI_TESTS AND TARGET railimpactd AND TARGET railimpact_cli)
  add_test(NAME docker_deps
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/docker_deps.sh
                   ${CMAKE_SOURCE_DIR}/docker/Dockerfile $<TARGET_FILE:railimpactd>
                   $<TARGET_FILE:railimpact_cli>)
  set_tests_properties(docker_deps PROPERTIES TIMEOUT 240 LABELS install SKIP_RETURN_CODE 77)
endif()

# docker_config: docker/haproxy.cfg is valid, and docker/ sets only variables that name a flag.
if(RI_TESTS AND TARGET railimpactd)
  add_test(NAME docker_config
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/docker_config.sh ${CMAKE_SOURCE_DIR}
                   $<TARGET_FILE:railimpactd>)
  set_tests_properties(docker_config PROPERTIES TIMEOUT 60 LABELS install SKIP_RETURN_CODE 77)
endif()

# programs_static_lapack: the programs link LAPACK statically (RI_STATIC_LAPACK, default ON).
if(RI_TESTS AND RI_STATIC_LAPACK AND TARGET railimpactd AND TARGET railimpact_cli)
  add_test(NAME programs_static_lapack
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/static_lapack.sh ${RI_LAPACK_STATIC}
                   $<TARGET_FILE:railimpactd> $<TARGET_FILE:railimpact_cli>)
  set_tests_properties(programs_static_lapack PROPERTIES TIMEOUT 60 LABELS install)
endif()
