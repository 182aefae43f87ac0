# The synthetic camera (rendered people with known FAPs).
add_library(eriface_synth STATIC synth_camera.cpp synth_source.cpp)
target_include_directories(eriface_synth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_synth PUBLIC eriface_render eriface_source PkgConfig::OPENCV nlohmann_json::nlohmann_json)
