# libFuzzer targets for every parser of outside input, built by the "fuzz" preset (clang,
# with AddressSanitizer and UndefinedBehaviorSanitizer over core). Each runs as a test for
# ERIFACE_FUZZ_SECONDS from its seed corpus (tests/fuzz/corpus/NAME, valid files) after the
# inputs of tests/fuzz/regressions/NAME (every finding kept as a regression);
# scripts/fuzz.sh runs them for longer.
set(ERIFACE_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz target runs as a test")
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

function(eriface_fuzz name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE eriface_core)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz.${name}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-fuzz.sh $<TARGET_FILE:${name}> ${ERIFACE_FUZZ_SECONDS}
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}
                   ${CMAKE_CURRENT_BINARY_DIR}/work/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

eriface_fuzz(fuzz_fap_file fuzz_fap_file.cpp)
eriface_fuzz(fuzz_model fuzz_model.cpp)
eriface_fuzz(fuzz_calibration fuzz_calibration.cpp)
eriface_fuzz(fuzz_personal fuzz_personal.cpp)
eriface_fuzz(fuzz_cascade fuzz_cascade.cpp)
target_include_directories(fuzz_personal PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
eriface_fuzz(fuzz_config fuzz_config.cpp ${PROJECT_SOURCE_DIR}/firmware-app/config.cpp)
target_include_directories(fuzz_config PRIVATE ${PROJECT_SOURCE_DIR}/firmware-app)
target_link_libraries(fuzz_config PRIVATE PkgConfig::TOMLPP)
# The V4L2 frame path with the capture code itself and the fake driver of tests/support
# (the fuzz preset builds core only: the camera's sources are compiled in here).
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
eriface_fuzz(fuzz_v4l2 fuzz_v4l2.cpp ${PROJECT_SOURCE_DIR}/platform/camera/v4l2_source.cpp
             ${PROJECT_SOURCE_DIR}/platform/camera/v4l2_io.cpp ${PROJECT_SOURCE_DIR}/platform/camera/pixel_convert.cpp)
target_include_directories(fuzz_v4l2 PRIVATE ${PROJECT_SOURCE_DIR}/platform ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(fuzz_v4l2 PRIVATE PkgConfig::TURBOJPEG)
# The cascade file through OpenCV's parser (Debian's OpenCV, linked as the program links it).
pkg_check_modules(OPENCV REQUIRED IMPORTED_TARGET opencv4)
eriface_fuzz(fuzz_cascade_xml fuzz_cascade_xml.cpp ${PROJECT_SOURCE_DIR}/platform/cascade/cascade_file.cpp)
target_include_directories(fuzz_cascade_xml PRIVATE ${PROJECT_SOURCE_DIR}/platform)
target_link_libraries(fuzz_cascade_xml PRIVATE PkgConfig::OPENCV)
# The glTF avatar loader (its sources compiled in; tinygltf, meshoptimizer and libwebp are
# Debian's, linked as the program links them).
pkg_check_modules(TINYGLTF REQUIRED IMPORTED_TARGET tinygltf)
pkg_check_modules(WEBP REQUIRED IMPORTED_TARGET libwebp)
find_package(meshoptimizer REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
eriface_fuzz(fuzz_gltf fuzz_gltf.cpp ${PROJECT_SOURCE_DIR}/platform/avatar/glb_meshopt.cpp
             ${PROJECT_SOURCE_DIR}/platform/avatar/gltf_avatar.cpp ${PROJECT_SOURCE_DIR}/platform/avatar/gltf_face.cpp
             ${PROJECT_SOURCE_DIR}/platform/avatar/gltf_points.cpp)
target_include_directories(fuzz_gltf PRIVATE ${PROJECT_SOURCE_DIR}/platform)
target_link_libraries(fuzz_gltf PRIVATE PkgConfig::TINYGLTF PkgConfig::WEBP PkgConfig::OPENCV meshoptimizer::meshoptimizer
                      nlohmann_json::nlohmann_json)
# The feature-point file beside an avatar and the rig built from it (on a sphere).
eriface_fuzz(fuzz_points fuzz_points.cpp ${PROJECT_SOURCE_DIR}/platform/avatar/gltf_points.cpp)
target_include_directories(fuzz_points PRIVATE ${PROJECT_SOURCE_DIR}/platform)
target_link_libraries(fuzz_points PRIVATE nlohmann_json::nlohmann_json)
