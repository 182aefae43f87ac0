# Installation layout and the two Debian packages (CPack DEB, one per component):
#   eriface (component kiosk): /usr/bin/eriface, /usr/share/eriface/default.erim,
#     /etc/eriface/eriface.toml (conffile), the unit, sysusers, tmpfiles and udev snippets, docs;
#   eriface-tools (component tools): /usr/bin/eriface-tools (training, evaluation,
#     benchmarks, detection, the synthetic camera), its docs.
# `scripts/build-deb.sh` builds them.
include(GNUInstallDirs)
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME kiosk)
set(ERIFACE_SYSTEMD_DIR lib/systemd/system)  # relative to the /usr prefix: /usr/lib/systemd/system

install(FILES ${PROJECT_SOURCE_DIR}/models/default.erim DESTINATION ${CMAKE_INSTALL_DATADIR}/eriface)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/eriface.service DESTINATION ${ERIFACE_SYSTEMD_DIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/eriface.sysusers DESTINATION lib/sysusers.d RENAME eriface.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/eriface.tmpfiles DESTINATION lib/tmpfiles.d RENAME eriface.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/60-eriface-gpio.rules DESTINATION lib/udev/rules.d)
# The kiosk's config: an absolute path, so that it lands in /etc and not under the prefix.
install(FILES ${PROJECT_SOURCE_DIR}/systemd/eriface.kiosk.toml DESTINATION /etc/eriface RENAME eriface.toml)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/architecture.md
              ${PROJECT_SOURCE_DIR}/systemd/eriface.toml.example
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/deb/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
# Debian wants the changelog gzip'ed with no timestamp (-n), so the package is reproducible.
set(ERIFACE_CHANGELOG_GZ ${PROJECT_BINARY_DIR}/changelog.gz)
add_custom_command(OUTPUT ${ERIFACE_CHANGELOG_GZ}
  COMMAND gzip -9 -n -c ${PROJECT_SOURCE_DIR}/systemd/deb/changelog > ${ERIFACE_CHANGELOG_GZ}
  DEPENDS ${PROJECT_SOURCE_DIR}/systemd/deb/changelog)
add_custom_target(eriface_changelog ALL DEPENDS ${ERIFACE_CHANGELOG_GZ})
install(FILES ${ERIFACE_CHANGELOG_GZ} DESTINATION ${CMAKE_INSTALL_DOCDIR})
# Every Debian package carries its copyright and changelog.
install(FILES ${PROJECT_SOURCE_DIR}/systemd/deb/copyright ${ERIFACE_CHANGELOG_GZ}
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/eriface-tools COMPONENT tools)

# The package.
if(NOT ERIFACE_DEB_ARCH)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
    set(ERIFACE_DEB_ARCH arm64)
  elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
    set(ERIFACE_DEB_ARCH armhf)
  else()
    set(ERIFACE_DEB_ARCH amd64)
  endif()
endif()
# -DERIFACE_PACKAGE_VERSION=X packages another version (the upgrade test); empty: the project's.
if(NOT ERIFACE_PACKAGE_VERSION)
  set(ERIFACE_PACKAGE_VERSION ${PROJECT_VERSION})
endif()
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL kiosk tools)
set(CPACK_PACKAGE_NAME eriface)
set(CPACK_PACKAGE_VERSION ${ERIFACE_PACKAGE_VERSION})
set(CPACK_PACKAGE_CONTACT "eriface developers <team@eriface.org>")
# Each package's first line is its synopsis (so CPACK_PACKAGE_DESCRIPTION_SUMMARY is left
# unset: CPack would prepend it to both); CPack indents the body (an empty line: " .").
set(CPACK_DEBIAN_KIOSK_PACKAGE_NAME eriface)
set(CPACK_DEBIAN_KIOSK_DESCRIPTION "camera-driven 3D avatar for kiosk devices
eriface shows a 3D avatar that mirrors the face of the person in front of
the kiosk's camera, in real time: face detection, expression ratio images,
eigen-ERI parameters and one support vector regression per MPEG-4 facial
animation parameter drive a GLES2 avatar on the screen through DRM/KMS.

A GPIO button calibrates the visitor's neutral face; the service reports
to systemd (notify, watchdog) and to the journal.")
set(CPACK_DEBIAN_KIOSK_FILE_NAME "eriface_${ERIFACE_PACKAGE_VERSION}_${ERIFACE_DEB_ARCH}.deb")
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME eriface-tools)
set(CPACK_DEBIAN_TOOLS_DESCRIPTION "eriface's training, evaluation and benchmark tools
eriface-tools trains and evaluates the ERI -> FAP models of eriface (PCA
and support vector regression), renders synthetic people with known facial
animation parameters, benchmarks the fixed-point engine against its float
references and runs the face detector on pictures and videos. The kiosk
needs none of it.")
set(CPACK_DEBIAN_TOOLS_FILE_NAME "eriface-tools_${ERIFACE_PACKAGE_VERSION}_${ERIFACE_DEB_ARCH}.deb")
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${ERIFACE_DEB_ARCH})
set(CPACK_DEBIAN_PACKAGE_SECTION video)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://eriface.org/")
# Shared libraries through dpkg-shlibdeps; what is read at run time by name on top.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_KIOSK_PACKAGE_DEPENDS "systemd, opencv-data, libegl-mesa0, libgl1-mesa-dri")
# The tools read the default model and the kiosk's config from the eriface package.
set(CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS "eriface (= ${ERIFACE_PACKAGE_VERSION}), opencv-data, libegl-mesa0, libgl1-mesa-dri")
set(CPACK_DEBIAN_TOOLS_PACKAGE_SECTION devel)
set(CPACK_DEBIAN_KIOSK_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/systemd/deb/postinst ${PROJECT_SOURCE_DIR}/systemd/deb/prerm
    ${PROJECT_SOURCE_DIR}/systemd/deb/postrm ${PROJECT_SOURCE_DIR}/systemd/deb/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
set(CPACK_STRIP_FILES TRUE)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
