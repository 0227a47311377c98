# packaging/ — what `cmake --install <build> [--prefix P]` installs, and the Debian package
# (`make deb`: CPack DEB from a build configured with CMAKE_INSTALL_PREFIX=/usr):
#   lib/librailimpact.so.<version> (SONAME librailimpact.so.<major>) and its links,
#   include/railimpact/*.h, lib/pkgconfig/railimpact.pc, lib/cmake/railimpact/ (the CMake
#   package: find_package(railimpact) → railimpact::railimpact), bin/railimpact (CLI),
#   bin/railimpactd (daemon, the dashboard compiled in), share/man/man1/railimpact.1,
#   share/man/man8/railimpactd.8, lib/systemd/system/railimpactd.service,
#   share/doc/railimpact/ (README and docs/*.md).
# The CLI and the daemon link the static library: they do not need the installed one.
# tests/install/run.sh (ctest install_prefix) installs into a temporary prefix and uses it.
include(CMakePackageConfigHelpers)
set(RI_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/railimpact)

install(TARGETS railimpact_shared EXPORT railimpactTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/core/include/railimpact
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(EXPORT railimpactTargets NAMESPACE railimpact:: DESTINATION ${RI_CMAKE_DIR})
configure_package_config_file(railimpactConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/railimpactConfig.cmake
                              INSTALL_DESTINATION ${RI_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/railimpactConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/railimpactConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/railimpactConfigVersion.cmake
        DESTINATION ${RI_CMAKE_DIR})

# railimpact.pc finds its prefix from its own directory (${pcfiledir}), so a prefix given
# to `cmake --install --prefix` works as well as the configured one.
file(RELATIVE_PATH RI_PC_TO_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
string(REGEX REPLACE "/$" "" RI_PC_TO_PREFIX "${RI_PC_TO_PREFIX}")
configure_file(railimpact.pc.in ${CMAKE_CURRENT_BINARY_DIR}/railimpact.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/railimpact.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(TARGET railimpact_cli)
  install(TARGETS railimpact_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(TARGET railimpactd)
  install(TARGETS railimpactd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  configure_file(railimpactd.service.in ${CMAKE_CURRENT_BINARY_DIR}/railimpactd.service @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/railimpactd.service
          DESTINATION lib/systemd/system)
endif()
install(FILES man/railimpact.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES man/railimpactd.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
install(FILES ${CMAKE_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}
        FILES_MATCHING PATTERN "*.md" PATTERN "screenshots" EXCLUDE)

# make deb → build-deb/railimpact_<version>_<arch>.deb
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME railimpact)
set(CPACK_PACKAGE_VENDOR railimpact)
set(CPACK_PACKAGE_CONTACT "railimpact maintainers <root@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "wheel/rail impact at rail joints: library, CLI and HTTP/JSON daemon")
set(CPACK_PACKAGE_DESCRIPTION
    "Predicts the impact force, loss of contact, equivalent roughness and sound power of a \
railway wheel passing a rail joint (Wu & Thompson, J. Sound Vib. 267 (2003)). Contains \
librailimpact, its headers, pkg-config and CMake files, the railimpact CLI and the \
railimpactd HTTP/JSON service with its dashboard and systemd unit.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
include(CPack)
