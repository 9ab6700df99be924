# Installation and the Debian package (CPack's DEB generator; docs/operations.md says why not
# debhelper). `cpack --config build/<preset>/CPackConfig.cmake` in a configured build writes
# forkliftd_VERSION_ARCH.deb; the architecture is the target's (amd64, or arm64 from the aarch64
# preset), its Depends come from dpkg-shlibdeps on the installed binaries.
include(GNUInstallDirs)

set(FORKLIFT_PACKAGING_DIR ${PROJECT_SOURCE_DIR}/packaging/debian)

install(TARGETS forkliftd forkliftctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# systemd and udev look in /usr/lib whatever the prefix: these paths are absolute.
install(FILES systemd/forkliftd.service DESTINATION /usr/lib/systemd/system)
install(FILES systemd/forkliftd.sysusers DESTINATION /usr/lib/sysusers.d RENAME forkliftd.conf)
install(FILES systemd/forkliftd.tmpfiles DESTINATION /usr/lib/tmpfiles.d RENAME forkliftd.conf)
install(FILES systemd/60-forklift-sensors.rules DESTINATION /usr/lib/udev/rules.d)
install(FILES systemd/80-forklift-can0.network DESTINATION /usr/lib/systemd/network)

# The configuration the unit starts with (a conffile: an operator's edits survive upgrades), and
# the simulated one with its scenarios, for a bench or a VM without the truck.
install(FILES config/forkliftd.toml DESTINATION /etc/forkliftd)
install(FILES config/sim.toml config/demo.toml config/bench.toml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/forkliftd/config)
install(DIRECTORY config/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/forkliftd/config)

# Documentation, with the Debian changelog and copyright where lintian expects them.
set(FORKLIFT_DOC_DIR ${CMAKE_INSTALL_DATADIR}/doc/forkliftd)
install(FILES README.md DESTINATION ${FORKLIFT_DOC_DIR})
install(DIRECTORY docs/ DESTINATION ${FORKLIFT_DOC_DIR}/docs FILES_MATCHING PATTERN "*.md")
install(FILES ${FORKLIFT_PACKAGING_DIR}/copyright DESTINATION ${FORKLIFT_DOC_DIR})
set(FORKLIFT_CHANGELOG_GZ ${PROJECT_BINARY_DIR}/packaging/changelog.gz)
add_custom_command(
  OUTPUT ${FORKLIFT_CHANGELOG_GZ}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/packaging
  # -n: no name or time stamp in the header, so the package is reproducible.
  COMMAND gzip -9n -c ${FORKLIFT_PACKAGING_DIR}/changelog > ${FORKLIFT_CHANGELOG_GZ}
  DEPENDS ${FORKLIFT_PACKAGING_DIR}/changelog
  VERBATIM)
set(FORKLIFT_MAN_GZ ${PROJECT_BINARY_DIR}/packaging/forkliftd.8.gz
                    ${PROJECT_BINARY_DIR}/packaging/forkliftctl.1.gz)
foreach(page forkliftd.8 forkliftctl.1)
  add_custom_command(
    OUTPUT ${PROJECT_BINARY_DIR}/packaging/${page}.gz
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/packaging
    COMMAND gzip -9n -c ${PROJECT_SOURCE_DIR}/packaging/man/${page} >
            ${PROJECT_BINARY_DIR}/packaging/${page}.gz
    DEPENDS ${PROJECT_SOURCE_DIR}/packaging/man/${page}
    VERBATIM)
endforeach()
add_custom_target(forklift_package_files ALL DEPENDS ${FORKLIFT_CHANGELOG_GZ} ${FORKLIFT_MAN_GZ})
install(FILES ${FORKLIFT_CHANGELOG_GZ} DESTINATION ${FORKLIFT_DOC_DIR})
install(FILES ${PROJECT_BINARY_DIR}/packaging/forkliftd.8.gz
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
install(FILES ${PROJECT_BINARY_DIR}/packaging/forkliftctl.1.gz
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME forkliftd)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_PACKAGE_CONTACT "forkliftd developers <maintainers@users.noreply.forkliftd.example>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "autonomous forklift controller daemon and command line")
# The extended description under the summary (lines under 80 characters).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "forkliftd reads Hokuyo UTM-30LX range finders, finds pallets and truck beds,\n\
tracks them with Kalman filters and drives the truck over SocketCAN until the\n\
tines are in the pallet, under a safety supervisor that stops the truck on any\n\
lost input. forkliftctl gives it directives, reads its status, calibrates the\n\
tine LIDAR and runs the simulator's campaigns.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # forkliftd_0.1.0_amd64.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# The maintainer scripts call systemd-sysusers and systemd-tmpfiles (deb-systemd-helper comes
# with init-system-helpers, which is essential).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${FORKLIFT_PACKAGING_DIR}/conffiles ${FORKLIFT_PACKAGING_DIR}/postinst
    ${FORKLIFT_PACKAGING_DIR}/prerm ${FORKLIFT_PACKAGING_DIR}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
  # The arm64 libraries are in the extracted root, not installed on this host: dpkg-shlibdeps
  # finds them there (-l) and names their packages from the root's own dpkg database, which
  # tools/setup.sh writes (tools/sysroot_dpkg_db.py). The environment is set when cpack runs.
  set(FORKLIFT_SYSROOT_ADMINDIR ${CMAKE_SYSROOT}/.forklift-dpkg)
  if(NOT EXISTS ${FORKLIFT_SYSROOT_ADMINDIR}/status)
    message(WARNING "no dpkg database in the arm64 root (${FORKLIFT_SYSROOT_ADMINDIR}): "
                    "run tools/setup.sh --cross-arm64 again before cpack")
  endif()
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${CMAKE_SYSROOT}/lib/aarch64-linux-gnu
                                                  ${CMAKE_SYSROOT}/usr/lib/aarch64-linux-gnu)
  set(FORKLIFT_CPACK_ENV ${PROJECT_BINARY_DIR}/packaging/cpack_environment.cmake)
  file(WRITE ${FORKLIFT_CPACK_ENV}
       "set(ENV{DPKG_ADMINDIR} \"${FORKLIFT_SYSROOT_ADMINDIR}\")\n"
       "set(ENV{DEB_HOST_ARCH} arm64)\n")
  set(CPACK_PROJECT_CONFIG_FILE ${FORKLIFT_CPACK_ENV})
endif()
include(CPack)
