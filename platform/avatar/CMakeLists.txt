# Avatars from glTF 2.0 files: loading (tinygltf, meshoptimizer, libwebp), morph blending, drawing.
add_library(eriface_avatar STATIC glb_meshopt.cpp gltf_avatar.cpp gltf_points.cpp gltf_face.cpp gltf_renderer.cpp gltf_view.cpp gltf_export.cpp)
target_include_directories(eriface_avatar PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_avatar PUBLIC eriface_core eriface_render PRIVATE PkgConfig::TINYGLTF meshoptimizer::meshoptimizer
                      PkgConfig::WEBP PkgConfig::OPENCV nlohmann_json::nlohmann_json)
