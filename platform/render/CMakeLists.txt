# Headless EGL and the GLES2 avatar renderer.
add_library(eriface_render STATIC egl_headless.cpp avatar_renderer.cpp avatar_view.cpp overlay_layer.cpp debug_overlay.cpp gl_util.cpp)
target_include_directories(eriface_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_render PUBLIC eriface_core PkgConfig::EGL PkgConfig::GLES2 PkgConfig::OPENCV)
