# Frame sources: video files (OpenCV); the device cameras come with their own issue.
add_library(eriface_source STATIC file_source.cpp)
target_include_directories(eriface_source PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_source PUBLIC PkgConfig::OPENCV)
