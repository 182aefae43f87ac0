# The two programs. `eriface` is what the kiosk package installs: run, calibrate, render,
# model info, enrollment; it links neither libsvm nor the synthetic camera (Eigen only as the
# headers of the enrollment's fit). `eriface-tools`
# (its own package) adds synth, train, eval, bench and detect, and the synthetic camera as
# a run source.
add_library(eriface_app STATIC cli.cpp run_cmd.cpp run_threads.cpp run_enroll.cpp devices.cpp config.cpp render_cmd.cpp model_cmd.cpp avatar_cmd.cpp)
target_include_directories(eriface_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(eriface_app PUBLIC eriface_core eriface_enroll eriface_render eriface_avatar eriface_cascade eriface_source eriface_camera
  eriface_gpio eriface_display eriface_service eriface_storage eriface_alloc_count PkgConfig::OPENCV PkgConfig::TOMLPP nlohmann_json::nlohmann_json)
target_compile_definitions(eriface_app PRIVATE ERIFACE_SOURCE_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim"
  ERIFACE_VERSION="${PROJECT_VERSION}")

add_executable(eriface main.cpp)
target_link_libraries(eriface PRIVATE eriface_app)
install(TARGETS eriface RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT kiosk)

add_executable(eriface-tools tools_main.cpp cli_tools.cpp synth.cpp dataset.cpp train_cmd.cpp eval_cmd.cpp enroll_eval.cpp
  bench_cmd.cpp detect_cmd.cpp label_cmd.cpp compare_cmd.cpp reduce_cmd.cpp winks_cmd.cpp)
target_link_libraries(eriface-tools PRIVATE eriface_app eriface_synth eriface_train eriface_teacher)
install(TARGETS eriface-tools RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
