# 64-bit ARM kiosk boards (Raspberry Pi 3/4/5 and similar, Debian arm64).
set(ERIFACE_TRIPLET aarch64-linux-gnu)
set(ERIFACE_PROCESSOR aarch64)
set(ERIFACE_QEMU qemu-aarch64)
include(${CMAKE_CURRENT_LIST_DIR}/cross-common.cmake)
