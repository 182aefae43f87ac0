# 32-bit ARM with hardware floating point (Debian armhf: ARMv7-A, VFPv3-D16, and NEON
# where the board has it; eriface's NEON kernels are chosen at run time on armhf).
set(ERIFACE_TRIPLET arm-linux-gnueabihf)
set(ERIFACE_PROCESSOR armv7l)
set(ERIFACE_QEMU qemu-arm)
include(${CMAKE_CURRENT_LIST_DIR}/cross-common.cmake)
