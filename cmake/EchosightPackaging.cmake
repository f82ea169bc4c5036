# Installation and the Debian package (issue #5; docs/operations.md).
#   cmake --install build                      # into CMAKE_INSTALL_PREFIX (and /etc/echosight)
#   (cd build && cpack -G DEB)                 # echosight_<version>_<arch>.deb
# The package installs to /usr: echosightd, echosight-headset, the systemd unit, the sysctl
# drop-in, the default config and Cyclone profiles in /etc/echosight (conffiles), the DDS Security
# setup script and the docs.
set(_es_unitdir lib/systemd/system)
set(_es_sysctldir lib/sysctl.d)
install(FILES ${CMAKE_SOURCE_DIR}/systemd/echosightd.service DESTINATION ${_es_unitdir})
install(FILES ${CMAKE_SOURCE_DIR}/systemd/99-echosight-sockets.conf DESTINATION ${_es_sysctldir})
install(FILES ${CMAKE_SOURCE_DIR}/systemd/echosightd.toml DESTINATION /etc/echosight)
install(FILES ${CMAKE_SOURCE_DIR}/pipeline/dds/profiles/network.xml DESTINATION /etc/echosight
        RENAME cyclonedds-network.xml)
install(FILES ${CMAKE_SOURCE_DIR}/pipeline/dds/profiles/loopback.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/echosight
        RENAME cyclonedds-loopback.xml)
install(PROGRAMS ${CMAKE_SOURCE_DIR}/scripts/dds-security-setup DESTINATION ${CMAKE_INSTALL_DATADIR}/echosight)
# The shipped weights, where an empty inference.weights finds them (bin/../share/echosight/weights).
install(FILES ${CMAKE_SOURCE_DIR}/inference/weights/pointnet_seg_cpu.esw
              ${CMAKE_SOURCE_DIR}/inference/weights/mvpcc_cpu.esw
        DESTINATION ${CMAKE_INSTALL_DATADIR}/echosight/weights)
install(FILES ${CMAKE_SOURCE_DIR}/docs/operations.md ${CMAKE_SOURCE_DIR}/docs/dds.md
              ${CMAKE_SOURCE_DIR}/docs/dds-security.md ${CMAKE_SOURCE_DIR}/docs/config.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME echosight)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "echosight maintainers <echosight@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "robot-held ultrasound probe to live 3D point cloud, DDS to AR glasses")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# Debian policy: binaries in a package are stripped. Unstripped, the RelWithDebInfo build made a
# 188 MB package from a 1.1 GB staging tree (stripped: 6.6 MB from 26 MB); two of those at once
# filled a CI machine's /tmp ("Problem copying the package").
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# Library dependencies from the binaries (dpkg-shlibdeps), plus what the scripts and unit use.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd, openssl")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "cyclonedds-tools")
# /etc files are conffiles (kept on upgrade when edited); postinst reloads systemd and sysctl.
set(_es_ctl ${CMAKE_BINARY_DIR}/debian-control)
file(MAKE_DIRECTORY ${_es_ctl})
file(WRITE ${_es_ctl}/conffiles "/etc/echosight/echosightd.toml\n/etc/echosight/cyclonedds-network.xml\n")
file(WRITE ${_es_ctl}/postinst "#!/bin/sh\nset -e\nif [ \"$1\" = configure ] && [ -d /run/systemd/system ]; then\n  systemctl daemon-reload || true\n  sysctl -q -p /usr/lib/sysctl.d/99-echosight-sockets.conf || true\nfi\n")
file(CHMOD ${_es_ctl}/postinst PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
           WORLD_READ WORLD_EXECUTE)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA "${_es_ctl}/conffiles;${_es_ctl}/postinst")
include(CPack)
