# eriface: camera-driven MPEG-4 facial expression avatar for kiosk devices.
cmake_minimum_required(VERSION 3.25)
project(eriface VERSION 0.1.0 LANGUAGES C CXX)
include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ERIFACE_WERROR "Treat compiler warnings as errors" OFF)
option(ERIFACE_BUILD_TESTS "Build the tests and benchmarks" ON)
option(ERIFACE_CORE_ONLY "Build only core/ (no OS libraries), e.g. for a bare cross build" OFF)
option(ERIFACE_FUZZ "Build core and the libFuzzer targets of tests/fuzz only (clang: the fuzz preset)" OFF)

# ccache when it is there (scripts/install-deps.sh installs it): the test command builds
# seven configurations from a clean clone, and most of their objects are the same from one
# run to the next. Paths are hashed relative to the source tree (CCACHE_BASEDIR, no
# working directory in the hash), so a clone elsewhere hits the same entries; ERIFACE_CCACHE=OFF
# turns it off.
option(ERIFACE_CCACHE "Compile through ccache when it is installed" ON)
find_program(ERIFACE_CCACHE_PROGRAM ccache)
if(ERIFACE_CCACHE AND ERIFACE_CCACHE_PROGRAM)
  set(launcher ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR} CCACHE_NOHASHDIR=1 ${ERIFACE_CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${launcher})
endif()

add_compile_options(-Wall -Wextra -Wpedantic)
# No fused multiply-add contraction: float results (the few float steps of the device path,
# the detector's scale tables) are then the same on x86_64 and on ARM, where FMA is native.
add_compile_options(-ffp-contract=off)
if(ERIFACE_WERROR)
  add_compile_options(-Werror)
endif()
if(CMAKE_CROSSCOMPILING)
  add_compile_options(-Wno-psabi)
endif()

find_package(PkgConfig REQUIRED)
include(cmake/Backends.cmake)

add_subdirectory(core)
if(NOT ERIFACE_CORE_ONLY)
  add_subdirectory(platform)
  add_subdirectory(firmware-app)
  include(cmake/Packaging.cmake)
endif()
if(ERIFACE_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
elseif(ERIFACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

eriface_print_summary()
