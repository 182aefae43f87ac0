# Shared by the cross toolchain files: Debian's cross compilers and multiarch libraries
# (dpkg --add-architecture ARCH; the -dev:ARCH packages), tests run under qemu-user.
# Expects ERIFACE_TRIPLET, ERIFACE_PROCESSOR and ERIFACE_QEMU.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR ${ERIFACE_PROCESSOR})

find_program(ERIFACE_CROSS_CC ${ERIFACE_TRIPLET}-gcc)
find_program(ERIFACE_CROSS_CXX ${ERIFACE_TRIPLET}-g++)
if(NOT ERIFACE_CROSS_CC OR NOT ERIFACE_CROSS_CXX)
  message(FATAL_ERROR "${ERIFACE_TRIPLET}-g++ not found: run scripts/install-cross-deps.sh "
                      "(it installs Debian's cross compilers, qemu-user and the multiarch packages)")
endif()
set(CMAKE_C_COMPILER ${ERIFACE_CROSS_CC})
set(CMAKE_CXX_COMPILER ${ERIFACE_CROSS_CXX})
set(CMAKE_LIBRARY_ARCHITECTURE ${ERIFACE_TRIPLET})

# Headers and libraries of the target only; programs (code generators) of the build machine.
set(CMAKE_FIND_ROOT_PATH /usr/${ERIFACE_TRIPLET} /)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# Debian's pkg-config cross wrapper searches /usr/lib/<triplet>/pkgconfig and /usr/share.
find_program(ERIFACE_CROSS_PKG_CONFIG ${ERIFACE_TRIPLET}-pkg-config)
if(ERIFACE_CROSS_PKG_CONFIG)
  set(PKG_CONFIG_EXECUTABLE ${ERIFACE_CROSS_PKG_CONFIG} CACHE FILEPATH "cross pkg-config")
else()
  set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${ERIFACE_TRIPLET}/pkgconfig:/usr/share/pkgconfig")
endif()

find_program(ERIFACE_QEMU_BIN ${ERIFACE_QEMU})
if(ERIFACE_QEMU_BIN)
  # ctest runs the cross-built tests through qemu-user; -L: the target's loader and libc.
  set(CMAKE_CROSSCOMPILING_EMULATOR ${ERIFACE_QEMU_BIN};-L;/usr/${ERIFACE_TRIPLET})
endif()
