# The kiosk's screen: DRM/KMS + GBM + EGL.
add_library(eriface_display STATIC kms_display.cpp)
target_include_directories(eriface_display PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_display PUBLIC eriface_render PkgConfig::DRM PkgConfig::GBM PkgConfig::EGL PkgConfig::GLES2)
