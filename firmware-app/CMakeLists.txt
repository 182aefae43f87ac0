# The eriface program.
add_executable(eriface main.cpp render_cmd.cpp synth.cpp run_cmd.cpp run_threads.cpp devices.cpp dataset.cpp train_cmd.cpp eval_cmd.cpp bench_cmd.cpp detect_cmd.cpp config.cpp alloc_count.cpp)
target_link_libraries(eriface PRIVATE eriface_core eriface_render eriface_synth eriface_cascade eriface_source eriface_camera eriface_gpio eriface_display eriface_service eriface_storage eriface_train PkgConfig::OPENCV PkgConfig::TOMLPP nlohmann_json::nlohmann_json)
install(TARGETS eriface RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
target_compile_definitions(eriface PRIVATE ERIFACE_SOURCE_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim")
