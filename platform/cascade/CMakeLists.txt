# Face detection glue: reading OpenCV cascade files into core's flat arrays.
add_library(eriface_cascade STATIC cascade_file.cpp)
target_include_directories(eriface_cascade PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_cascade PUBLIC eriface_core PkgConfig::OPENCV)
