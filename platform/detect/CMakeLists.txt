# Face detection glue: reading OpenCV cascade files into core's flat arrays.
add_library(eriface_detect STATIC cascade_file.cpp)
target_include_directories(eriface_detect PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_detect PUBLIC eriface_core PkgConfig::OPENCV)
