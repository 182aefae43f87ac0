# Frame sources: the interface every source implements, and video files (OpenCV).
add_library(eriface_source STATIC file_source.cpp)
target_include_directories(eriface_source PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_source PUBLIC eriface_core PkgConfig::OPENCV)
