# Cameras: V4L2 (with the pixel conversions and MJPEG through TurboJPEG) and libcamera.
add_library(eriface_camera STATIC pixel_convert.cpp v4l2_io.cpp v4l2_source.cpp libcamera_source.cpp)
target_include_directories(eriface_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_camera PUBLIC eriface_source eriface_core PkgConfig::TURBOJPEG PkgConfig::LIBCAMERA)
