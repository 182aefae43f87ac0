# Tests: core unit tests, golden images through headless EGL, the synthetic camera, the
# command line, and benchmarks.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(eriface_test_support INTERFACE)
target_include_directories(eriface_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(eriface_test_support INTERFACE eriface_alloc_count)

add_executable(core_tests
  unit/test_fap_table.cpp
  unit/test_fap_file.cpp
  unit/test_expressions.cpp
  unit/test_face_def.cpp
  unit/test_avatar.cpp
  unit/test_point_rig.cpp
  unit/test_eri_engine.cpp
  unit/test_flow.cpp
  unit/test_eri_light.cpp
  unit/test_digest.cpp
  unit/test_enrollment.cpp
  unit/test_accuracy.cpp
  teacher/test_mesh_faps.cpp)
target_link_libraries(core_tests PRIVATE eriface_core eriface_test_support GTest::gtest_main)
target_compile_definitions(core_tests PRIVATE ERIFACE_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim")
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

# The pipeline's lock-free hand-off (also the whole suite of the `tsan` preset).
find_package(Threads REQUIRED)
add_executable(pipeline_tests pipeline/test_primitives.cpp pipeline/test_calibration.cpp)
target_link_libraries(pipeline_tests PRIVATE eriface_core eriface_test_support Threads::Threads GTest::gtest_main)
gtest_discover_tests(pipeline_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)

# Mesa's driver is unloaded by eglTerminate(); LeakSanitizer then reports ~100 bytes the
# driver kept, from an "<unknown module>" that no suppression can name. Leak checking stays
# on for everything that does not load the GL driver.
set(EGL_TEST_ENV "")
if(CMAKE_CXX_FLAGS MATCHES "sanitize=address")
  set(EGL_TEST_ENV "ASAN_OPTIONS=detect_leaks=0")
endif()

if(NOT ERIFACE_CORE_ONLY)
  add_executable(render_tests render/test_golden.cpp)
  target_link_libraries(render_tests PRIVATE eriface_render eriface_test_support PkgConfig::OPENCV nlohmann_json::nlohmann_json
    Threads::Threads GTest::gtest_main)
  target_compile_definitions(render_tests PRIVATE ERIFACE_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
    ERIFACE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data" ERIFACE_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim")
  gtest_discover_tests(render_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS render ENVIRONMENT "${EGL_TEST_ENV}")

  # glTF avatars: the loader and the morph binding on meshes built by the test; the VALID
  # avatar of the shared data (ERIFACE_SHARED) too when configure finds it, and says so.
  set(ERIFACE_SHARED "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "the shared data folder (realfaces, teacher models, avatars)")
  set(VALID_AVATAR "${ERIFACE_SHARED}/avatars/Hispanic_F_2_Casual.glb")
  add_executable(gltf_tests render/test_gltf.cpp)
  target_link_libraries(gltf_tests PRIVATE eriface_avatar eriface_test_support meshoptimizer::meshoptimizer PkgConfig::OPENCV
    nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(gltf_tests PRIVATE ERIFACE_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}"
    ERIFACE_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
  if(EXISTS "${VALID_AVATAR}")
    target_compile_definitions(gltf_tests PRIVATE ERIFACE_VALID_AVATAR="${VALID_AVATAR}")
  else()
    message(STATUS "GltfValid.*: not built (${VALID_AVATAR} is missing)")
  endif()
  gtest_discover_tests(gltf_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS render ENVIRONMENT "${EGL_TEST_ENV}")

  add_executable(synth_tests synth/test_synth.cpp)
  target_link_libraries(synth_tests PRIVATE eriface_synth eriface_test_support PkgConfig::OPENCV GTest::gtest_main)
  target_compile_definitions(synth_tests PRIVATE ERIFACE_BINARY="$<TARGET_FILE:eriface-tools>" ERIFACE_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim"
    ERIFACE_CASCADE="/usr/share/opencv4/lbpcascades/lbpcascade_frontalface_improved.xml")
  gtest_discover_tests(synth_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS synth TIMEOUT 1500 ENVIRONMENT "${EGL_TEST_ENV}")

  # The vision stage called directly (no program started): the default model on synthetic frames.
  add_executable(vision_tests pipeline/test_vision_stage.cpp)
  target_link_libraries(vision_tests PRIVATE eriface_cascade eriface_synth eriface_enroll eriface_test_support GTest::gtest_main)
  target_compile_definitions(vision_tests PRIVATE ERIFACE_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim")
  gtest_discover_tests(vision_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline ENVIRONMENT "${EGL_TEST_ENV}")

  # The personal model's fit (enrollment).
  add_executable(enroll_tests eri/test_personal_fit.cpp)
  target_link_libraries(enroll_tests PRIVATE eriface_enroll eriface_test_support GTest::gtest_main)
  gtest_discover_tests(enroll_tests DISCOVERY_TIMEOUT 60)

  # The teacher's head-pose removal (3-D, from the mesh's depth).
  add_executable(teacher_tests teacher/test_head_pose.cpp)
  target_link_libraries(teacher_tests PRIVATE eriface_teacher GTest::gtest_main)
  gtest_discover_tests(teacher_tests DISCOVERY_TIMEOUT 60)

  add_executable(train_tests eri/test_trainer.cpp)
  target_link_libraries(train_tests PRIVATE eriface_train GTest::gtest_main)
  gtest_discover_tests(train_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine)

  add_executable(engine_tests eri/test_engine_e2e.cpp)
  target_link_libraries(engine_tests PRIVATE eriface_synth GTest::gtest_main)
  target_compile_definitions(engine_tests PRIVATE ERIFACE_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim")
  gtest_discover_tests(engine_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine ENVIRONMENT "${EGL_TEST_ENV}")

  # Face detection against OpenCV: synthetic people and photographs from Debian packages.
  set(ERIFACE_TEST_IMAGES ${PROJECT_SOURCE_DIR}/build/test-images)
  add_executable(detect_tests detect/test_lbp_agreement.cpp detect/test_tracking.cpp)
  target_link_libraries(detect_tests PRIVATE eriface_cascade eriface_synth eriface_test_support GTest::gtest_main)
  target_compile_definitions(detect_tests PRIVATE ERIFACE_TEST_IMAGES="${ERIFACE_TEST_IMAGES}"
    ERIFACE_FUZZ_REGRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions")
  gtest_discover_tests(detect_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS detect TIMEOUT 1500 ENVIRONMENT "${EGL_TEST_ENV}")

  # The pipeline end to end (real time, notify socket, watchdog, calibration).
  add_executable(calib_writer pipeline/calib_writer.cpp)
  target_link_libraries(calib_writer PRIVATE eriface_storage)
  add_executable(run_tests pipeline/test_run.cpp)
  target_link_libraries(run_tests PRIVATE eriface_storage PkgConfig::OPENCV nlohmann_json::nlohmann_json GTest::gtest_main)
  # The tools program: its run is the kiosk's (one library) and also takes synth: sources.
  target_compile_definitions(run_tests PRIVATE ERIFACE_BINARY="$<TARGET_FILE:eriface-tools>"
    ERIFACE_CALIB_WRITER="$<TARGET_FILE:calib_writer>" ERIFACE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  if(EXISTS "${VALID_AVATAR}")
    target_compile_definitions(run_tests PRIVATE ERIFACE_VALID_AVATAR="${VALID_AVATAR}")
  endif()
  # RUN_SERIAL: the real-time test measures frames per second on this machine's two cores.
  gtest_discover_tests(run_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline RUN_SERIAL TRUE TIMEOUT 900
    ENVIRONMENT "${EGL_TEST_ENV}")

  # Device backends against fakes that behave like the kernel.
  add_executable(device_tests camera/test_v4l2.cpp gpio/test_button.cpp service/test_metrics.cpp)
  target_include_directories(device_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(device_tests PRIVATE eriface_camera eriface_gpio eriface_service eriface_test_support PkgConfig::OPENCV
    GTest::gtest_main)
  target_compile_definitions(device_tests PRIVATE ERIFACE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(device_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS device)

  # The kiosk VM test's frame feeder (tests/vm): runs inside the VM, next to the package.
  add_executable(eriface-vm-feeder vm/feeder.cpp)
  target_link_libraries(eriface-vm-feeder PRIVATE PkgConfig::OPENCV)

  # Command line: exit codes and messages on bad input.
  set(CLI ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.sh)
  set(DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
  # cli_test: the kiosk program (eriface); tools_test: eriface-tools.
  macro(cli_test name code pattern)
    add_test(NAME cli.${name} COMMAND ${CLI} ${code} "${pattern}" $<TARGET_FILE:eriface> ${ARGN})
  endmacro()
  macro(tools_test name code pattern)
    add_test(NAME cli.${name} COMMAND ${CLI} ${code} "${pattern}" $<TARGET_FILE:eriface-tools> ${ARGN})
  endmacro()
  set(TOOLS $<TARGET_FILE:eriface-tools>)
  # The kiosk program is apart from the tools: no synthetic camera, no training libraries.
  cli_test(kiosk_refuses_synth 2 "synth:seed=1: the synthetic camera is part of eriface-tools .eriface-tools run --source synth:seed=1." run --source synth:seed=1 --display none --frames 1 --state-dir /tmp/eriface-cli-dev)
  cli_test(kiosk_has_no_train 2 "train is a subcommand of eriface-tools" train --data x --out y.erim)
  add_test(NAME cli.kiosk_links_no_training_libraries COMMAND bash -c
           "! ldd $<TARGET_FILE:eriface> | grep -E 'libsvm|libEigen' && ldd ${TOOLS} | grep -q libsvm")
  cli_test(no_subcommand 2 "subcommand" )
  # A machine without a camera, a DRM device or a GPIO chip (this one): one message each.
  cli_test(devices_missing_camera 1 "^eriface: camera: v4l2:/dev/video0: no such device; is the camera plugged in" run --config ${DATA}/config/devices.toml --state-dir /tmp/eriface-cli-dev)
  cli_test(devices_missing_display 1 "^eriface: display: no DRM/KMS device" run --config ${DATA}/config/devices.toml --state-dir /tmp/eriface-cli-dev)
  cli_test(devices_missing_gpio 1 "^eriface: gpio: gpiochip0: no such GPIO chip" run --config ${DATA}/config/devices.toml --state-dir /tmp/eriface-cli-dev)
  cli_test(libcamera_missing 1 "^eriface: camera: libcamera: no camera found" run --source libcamera --display none --state-dir /tmp/eriface-cli-dev)
  cli_test(kms_device_missing 1 "^eriface: display: /dev/dri/card7: No such file or directory" run --display kms:/dev/dri/card7 --state-dir /tmp/eriface-cli-dev)
  # Avatars from files: a missing or broken file stops the start, naming it.
  tools_test(avatar_missing 2 "^eriface: /nonexistent/head.glb: no such file ..avatar. file" run --avatar /nonexistent/head.glb --display headless --frames 1 --state-dir /tmp/eriface-cli-dev)
  add_test(NAME cli.avatar_not_gltf COMMAND ${CLI} 2 "^eriface: tests/data/good.fap: not a glTF 2.0 file eriface can read" ${TOOLS} run --config ${DATA}/config/avatar_not_gltf.toml --display headless --frames 1 --state-dir /tmp/eriface-cli-dev)
  set_tests_properties(cli.avatar_not_gltf PROPERTIES WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} ENVIRONMENT "${EGL_TEST_ENV}")
  cli_test(avatar_bad_scheme 2 "avatar.morphs.*arkit" run --config ${DATA}/config/avatar_bad_scheme.toml --display none --frames 1 --state-dir /tmp/eriface-cli-dev)
  add_test(NAME cli.avatar_export_and_info COMMAND ${CLI} 0 "arkit scheme: 32 of 32 rules, 28 of 28 morphs" bash -c
           "$<TARGET_FILE:eriface> avatar export --out /tmp/eriface-cli-head.glb && $<TARGET_FILE:eriface> avatar info /tmp/eriface-cli-head.glb")
  # The feature points beside an avatar (option 2): written by the export, driving it when
  # asked, and a broken or missing file named.
  set(PTS /tmp/eriface-cli-points)
  add_test(NAME cli.avatar_points_info COMMAND ${CLI} 0 "feature points: 82 points, 46 FAPs, [0-9]+ vertices moved, 2 eyeballs turned" bash -c
           "rm -rf ${PTS} && $<TARGET_FILE:eriface> avatar export --out ${PTS}/head.glb && test -s ${PTS}/head.fdp.json && $<TARGET_FILE:eriface> avatar info ${PTS}/head.glb --morphs points")
  add_test(NAME cli.avatar_points_render COMMAND ${CLI} 0 "rendered 3 frames" bash -c
           "rm -rf ${PTS}r && $<TARGET_FILE:eriface> avatar export --out ${PTS}r/head.glb && $<TARGET_FILE:eriface> render --fap ${DATA}/good.fap --avatar ${PTS}r/head.glb --morphs points --width 160 --height 120 --out ${PTS}r/frames")
  add_test(NAME cli.avatar_points_corrupt COMMAND ${CLI} 2 "^eriface: ${PTS}c/head.fdp.json: not a JSON object" bash -c
           "rm -rf ${PTS}c && $<TARGET_FILE:eriface> avatar export --out ${PTS}c/head.glb && echo '{' > ${PTS}c/head.fdp.json && ${TOOLS} run --avatar ${PTS}c/head.glb --display headless --frames 1 --state-dir /tmp/eriface-cli-dev")
  add_test(NAME cli.avatar_points_missing COMMAND ${CLI} 2 "no feature points beside it .${PTS}m/head.fdp.json" bash -c
           "rm -rf ${PTS}m && $<TARGET_FILE:eriface> avatar export --out ${PTS}m/head.glb && rm ${PTS}m/head.fdp.json && $<TARGET_FILE:eriface> avatar info ${PTS}m/head.glb --morphs points")
  set_tests_properties(cli.avatar_points_info cli.avatar_points_render cli.avatar_points_corrupt cli.avatar_points_missing
                       PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")
  cli_test(render_avatar_not_gltf 2 "good.fap: not a glTF 2.0 file" render --fap ${DATA}/good.fap --out /tmp/eriface-cli-render --avatar ${DATA}/good.fap)
  cli_test(record_needs_headless 2 "--record needs --display headless" run --display kms --record /tmp/eriface-cli.avi)
  cli_test(unknown_flag 2 "not expected.*--bogus" render --fap x.fap --out y.avi --bogus)
  cli_test(fap_missing_file 2 "cannot open" render --fap ${DATA}/does-not-exist.fap --out /tmp/eriface-cli.avi)
  cli_test(fap_frame_count_huge 2 "big_count.fap:1: header: frame count 10000000000000000000 is more than 10000000 frames" render --fap ${DATA}/big_count.fap --out /tmp/eriface-cli.avi)
  cli_test(fap_fps_tiny 2 "tiny_fps.fap:1: header: frame rate 1e-300 is outside 0.1-1000" render --fap ${DATA}/tiny_fps.fap --out /tmp/eriface-cli.avi)
  cli_test(fap_is_a_folder 2 "config: not a regular file .a directory.; give the FAP file itself" render --fap ${DATA}/config --out /tmp/eriface-cli.avi)
  add_test(NAME cli.detect_tiny_image COMMAND ${CLI} 2 "1x1 pixels is smaller than the face detector's window" bash -c
           "mkdir -p ${CMAKE_CURRENT_BINARY_DIR}/cli-tmp && python3 -c \"import struct,zlib;c=lambda t,d:struct.pack('>I',len(d))+t+d+struct.pack('>I',zlib.crc32(t+d));open('${CMAKE_CURRENT_BINARY_DIR}/cli-tmp/one.png','wb').write(bytes([137,80,78,71,13,10,26,10])+c(b'IHDR',struct.pack('>IIBBBBB',1,1,8,0,0,0,0))+c(b'IDAT',zlib.compress(bytes(2)))+c(b'IEND',b''))\" && ${TOOLS} detect --image ${CMAKE_CURRENT_BINARY_DIR}/cli-tmp/one.png")
  cli_test(fap_missing_header 2 "header" render --fap ${DATA}/bad_header.fap --out /tmp/eriface-cli.avi)
  cli_test(fap_token_count 2 "bad_tokens.fap:4: value line of frame 0: expected 3 tokens" render --fap ${DATA}/bad_tokens.fap --out /tmp/eriface-cli.avi)
  cli_test(fap_non_numeric 2 "'abc' is not a number" render --fap ${DATA}/bad_value.fap --out /tmp/eriface-cli.avi)
  cli_test(fap_out_of_range 2 "FAP 69, which is outside 1-68" render --fap ${DATA}/bad_fap69.fap --out /tmp/eriface-cli.avi)
  add_test(NAME cli.egl_unavailable COMMAND ${CLI} 1 "EGL" $<TARGET_FILE:eriface> render --fap ${DATA}/good.fap --out /tmp/eriface-cli.avi)
  set_tests_properties(cli.egl_unavailable PROPERTIES ENVIRONMENT "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent/egl.json;__EGL_VENDOR_LIBRARY_DIRS=/nonexistent;${EGL_TEST_ENV}")
  add_test(NAME cli.render_ok COMMAND ${CLI} 0 "rendered 3 frames" $<TARGET_FILE:eriface> render --fap ${DATA}/good.fap --out ${CMAKE_CURRENT_BINARY_DIR}/cli-render.avi)
  set_tests_properties(cli.render_ok PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")

  add_test(NAME cli.detect_image COMMAND ${CLI} 0 "box 188,85 74x74  eyes \\(24[0-9]\\.[0-9], 10[0-9]\\.[0-9]\\) \\(20[0-9]\\.[0-9], 10[0-9]\\.[0-9]\\)" ${TOOLS} detect --image ${ERIFACE_TEST_IMAGES}/astronaut.png --opencv)
  add_test(NAME cli.detect_missing_image COMMAND ${CLI} 2 "nope.png: cannot be read as an image" ${TOOLS} detect --image ${CMAKE_CURRENT_BINARY_DIR}/nope.png)
  add_test(NAME cli.detect_corrupt_cascade COMMAND ${CLI} 2 "xml_bad_declaration_segv: OpenCV's parser crashed on it" ${TOOLS} detect --image ${ERIFACE_TEST_IMAGES}/astronaut.png --cascade ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/fuzz_cascade_xml/xml_bad_declaration_segv)
  add_test(NAME cli.detect_haar_cascade COMMAND ${CLI} 2 "haarcascade_eye.xml: featureType is 'HAAR', expected LBP" ${TOOLS} detect --image ${ERIFACE_TEST_IMAGES}/astronaut.png --cascade /usr/share/opencv4/haarcascades/haarcascade_eye.xml)

  # Config, calibration and model errors of `eriface run`.
  set(BIN $<TARGET_FILE:eriface>)
  set(TMP ${CMAKE_CURRENT_BINARY_DIR}/cli-tmp)
  set(CFG ${DATA}/config)
  cli_test(config_unknown_key 2 "unknown_key.toml:6: display.colour is not a known key" run --config ${CFG}/unknown_key.toml --frames 1)
  cli_test(config_wrong_type 2 "wrong_type.toml:2: calibration.frames must be an integer" run --config ${CFG}/wrong_type.toml --frames 1)
  cli_test(config_out_of_range 2 "out_of_range.toml:2: filter.beta = 99.000000 is outside 0" run --config ${CFG}/out_of_range.toml --frames 1)
  cli_test(config_bad_display 2 "bad_display.toml:2: display.kind = .hologram. is not one of headless, none, kms" run --config ${CFG}/bad_display.toml --frames 1)
  cli_test(config_grid_too_fine 2 "grid_too_fine.toml:3: display.head_rows = 250 is outside 40-200" run --config ${CFG}/grid_too_fine.toml --frames 1)
  cli_test(config_not_toml 2 "not_toml.toml:1: not valid TOML" run --config ${CFG}/not_toml.toml --frames 1)
  cli_test(config_missing 2 "nope.toml: no such config file" run --config ${CFG}/nope.toml --frames 1)
  cli_test(config_is_a_folder 2 "config: not a regular file .a directory.; give the config file itself" run --config ${CFG} --frames 1)
  cli_test(config_is_a_device 2 "/dev/zero: not a regular file .a device, socket or pipe.; give the config file itself" run --config /dev/zero --frames 1)
  cli_test(run_model_missing 2 "cannot open the model file" run --model ${DATA}/nope.erim --display none --frames 1)
  # Outputs are checked at start: a run whose results cannot be written is refused at once.
  cli_test(run_stats_json_is_a_folder 2 "--stats-json .*: is a folder; give the path of a file to write" run --display none --frames 1 --state-dir ${TMP}/out-state --stats-json ${DATA})
  cli_test(run_fap_out_unwritable 2 "--fap-out /proc/eriface.fap: cannot write in /proc" run --display none --frames 1 --state-dir ${TMP}/out-state --fap-out /proc/eriface.fap)
  cli_test(run_pid_file_unwritable 2 "--pid-file /proc/eriface.pid: cannot write in /proc" run --display none --frames 1 --state-dir ${TMP}/out-state --pid-file /proc/eriface.pid)
  cli_test(run_state_dir_is_a_file 2 "state_dir .*good.fap .where the calibration is saved; --state-dir.: is not a folder" run --display none --frames 1 --state-dir ${DATA}/good.fap)
  cli_test(run_state_dir_under_proc 2 "state_dir /proc/eriface .where the calibration is saved; --state-dir.: cannot be made" run --display none --frames 1 --state-dir /proc/eriface)
  add_test(NAME cli.run_state_dir_empty COMMAND ${CLI} 2 "--state-dir: must not be empty" bash -c "$<TARGET_FILE:eriface> run --display none --frames 1 --state-dir ''")
  add_test(NAME cli.run_calibration_corrupt COMMAND ${CLI} 0 "calibration.eric: CRC mismatch: the file is corrupt; calibrate again; waiting for a calibration" bash -c
           "rm -rf ${TMP}/corrupt-state && ${TOOLS} run --source synth:seed=2 --display none --frames 30 --calibrate-from-start --state-dir ${TMP}/corrupt-state >/dev/null 2>&1 && printf 'XXXX' | dd of=${TMP}/corrupt-state/calibration.eric bs=1 seek=500 conv=notrunc 2>/dev/null && ${TOOLS} run --source synth:seed=2 --display none --frames 30 --state-dir ${TMP}/corrupt-state")
  add_test(NAME cli.run_calibration_missing COMMAND ${CLI} 0 "no calibration yet .press the calibration button with a neutral face.; waiting for a calibration" ${TOOLS} run --source synth:seed=2 --display none --frames 30 --state-dir ${TMP}/empty-state)
  add_test(NAME cli.run_file_source COMMAND ${CLI} 0 "30 frames displayed" bash -c
           "rm -rf ${TMP}/fs && ${TOOLS} synth --out ${TMP}/fs --frames 30 --seed 6 >/dev/null && ${BIN} run --source file:${TMP}/fs/video.avi --display none --free-run --calibrate-from-start --state-dir ${TMP}/fs")
  # A clip shorter than the calibration: the FAPs are written, the run says why they mean
  # little and fails (a still photograph is such a clip).
  add_test(NAME cli.run_file_too_short_to_calibrate COMMAND ${CLI} 1 "the calibration from the start did not finish: the clip ended after 10 frames, with 10 of the 24 neutral frames collected" bash -c
           "rm -rf ${TMP}/short && ${TOOLS} synth --out ${TMP}/short --frames 10 --seed 6 >/dev/null && ${BIN} run --source file:${TMP}/short/video.avi --display none --free-run --calibrate-from-start --state-dir ${TMP}/short --fap-out ${TMP}/short/out.fap; rc=$?; test -s ${TMP}/short/out.fap || { echo 'no FAP file written'; exit 9; }; exit $rc")
  # Composite winks (eriface-tools winks): a synthetic person's blink joined to an open frame
  # at the midline; the default model tells the closed eye from the open one. A stills folder
  # and a clip without a blink are clear errors.
  add_test(NAME cli.winks_from_a_blink COMMAND ${CLI} 0 "winks .one upper lid closed, the other open.: 20 frames, the closed lid's estimate above the open one's in (9[0-9]|100) %" bash -c
           "rm -rf ${TMP}/wk ${TMP}/wk-w && ${TOOLS} synth --out ${TMP}/wk --frames 96 --seed 6 >/dev/null && ${TOOLS} winks --data ${TMP}/wk --out ${TMP}/wk-w && ${TOOLS} eval --model ${PROJECT_SOURCE_DIR}/models/default.erim --data ${TMP}/wk-w")
  add_test(NAME cli.winks_refuses_stills COMMAND ${CLI} 2 "not labelled from a clip .source_kind \"stills\".: two stills' heads differ" bash -c
           "rm -rf ${TMP}/wks && ${TOOLS} synth --out ${TMP}/wks --frames 30 --seed 6 >/dev/null && sed -i 's/^{/{\"source_kind\":\"stills\",/' ${TMP}/wks/meta.json && ${TOOLS} winks --data ${TMP}/wks --out ${TMP}/wks-w")
  add_test(NAME cli.winks_bad_eye_centres COMMAND ${CLI} 2 "meta.json: frame 80's eye_left is not .x, y. .two numbers." bash -c
           "rm -rf ${TMP}/wke && ${TOOLS} synth --out ${TMP}/wke --frames 96 --seed 6 >/dev/null && sed -i 's/\"eye_left\": \\[/\"eye_left\": \"x\", \"was\": [/g' ${TMP}/wke/meta.json && ${TOOLS} winks --data ${TMP}/wke --out ${TMP}/wke-w")
  add_test(NAME cli.winks_needs_a_blink COMMAND ${CLI} 2 "no blink .both upper lids labelled above 900 FAPU. to make winks from" bash -c
           "rm -rf ${TMP}/wkn && ${TOOLS} synth --out ${TMP}/wkn --frames 30 --seed 6 >/dev/null && ${TOOLS} winks --data ${TMP}/wkn --out ${TMP}/wkn-w")
  add_test(NAME cli.run_calibration_is_a_folder COMMAND ${CLI} 0 "calibration.eric: not a regular file .a directory.; give the calibration file itself; waiting for a calibration" bash -c
           "rm -rf ${TMP}/folder-state && mkdir -p ${TMP}/folder-state/calibration.eric && ${TOOLS} run --source synth:seed=2 --display none --frames 5 --state-dir ${TMP}/folder-state")
  add_test(NAME cli.run_file_missing COMMAND ${CLI} 2 "file:/nonexistent.avi: no such file" ${BIN} run --source file:/nonexistent.avi --display none)
  set_tests_properties(cli.run_calibration_corrupt cli.run_calibration_missing cli.run_calibration_is_a_folder cli.run_file_source cli.run_file_too_short_to_calibrate cli.winks_from_a_blink cli.winks_refuses_stills cli.winks_needs_a_blink cli.winks_bad_eye_centres PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")

  # Enrollment: requests, a corrupt personal model, config errors; then the whole story
  # through `eriface run` (tests/cli/enrollment.sh: not in the sanitizer builds, as it checks
  # the real-time rate).
  cli_test(enroll_no_instance 2 "nope.pid: no running eriface found" enroll --pid-file ${TMP}/nope.pid)
  cli_test(config_enrollment_unknown_expression 2 "enrollment.toml:2: enrollment.expressions: enrollment: unknown expression .sneeze." run --config ${CFG}/enrollment.toml --frames 1)
  add_test(NAME cli.run_personal_corrupt COMMAND ${CLI} 0 "personal model not used: .*personal.erip: wrong magic: not an eriface personal model; the generic model is used" bash -c
           "rm -rf ${TMP}/personal-state && mkdir -p ${TMP}/personal-state && printf 'not a model at all' > ${TMP}/personal-state/personal.erip && ${TOOLS} run --source synth:seed=2 --display none --frames 5 --state-dir ${TMP}/personal-state")
  set_tests_properties(cli.run_personal_corrupt PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")
  if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
    add_test(NAME cli.enrollment COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/enrollment.sh ${TOOLS} ${BIN} ${TMP}/enrollment)
    set_tests_properties(cli.enrollment PROPERTIES LABELS synth RUN_SERIAL TRUE TIMEOUT 600 ENVIRONMENT "${EGL_TEST_ENV}")
    # eval --enroll and its dump on an imitating synthetic person (rendering 870 frames: left
    # out of the sanitizer builds for time; the fit's own tests run there).
    add_test(NAME cli.eval_enroll COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_enroll.sh ${TOOLS} ${TMP}/eval-enroll)
    set_tests_properties(cli.eval_enroll PROPERTIES LABELS synth TIMEOUT 600)
  endif()

  # The state directory made unwritable (immutable for root), or full (a small tmpfs: root),
  # while the service runs: a calibration then is used but not saved, the old file stays,
  # the run goes on.
  add_test(NAME cli.state_dir_unwritable_during_a_save COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/state_dir_fault.sh ${TOOLS}
           ${TMP}/state-readonly readonly)
  add_test(NAME cli.state_dir_full_during_a_save COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/state_dir_fault.sh ${TOOLS}
           ${TMP}/state-full full)
  set_tests_properties(cli.state_dir_unwritable_during_a_save cli.state_dir_full_during_a_save PROPERTIES TIMEOUT 300
                       ENVIRONMENT "${EGL_TEST_ENV}")

  # SIGTERM at six moments of a calibration: a clean stop each time, the calibration on disk
  # the old one or a new whole one.
  # (Not in the sanitizer builds: seven starts of the synthetic camera, minutes there.)
  if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
    add_test(NAME cli.sigterm_during_a_calibration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/sigterm_calibration.sh ${TOOLS}
             ${TMP}/sigterm-calibration)
    set_tests_properties(cli.sigterm_during_a_calibration PROPERTIES TIMEOUT 600 ENVIRONMENT "${EGL_TEST_ENV}")
  endif()

  # The Prometheus textfile, scraped through Debian's node-exporter (scripts/fetch-test-tools.sh
  # extracts it into build/test-tools; the test fails, saying so, without it).
  add_test(NAME cli.metrics COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/metrics.sh ${TOOLS}
           ${PROJECT_SOURCE_DIR}/build/test-tools/prometheus-node-exporter ${TMP}/metrics)
  set_tests_properties(cli.metrics PROPERTIES TIMEOUT 300 ENVIRONMENT "${EGL_TEST_ENV}")

  # The wall clock moved an hour back and a day ahead under a running service (libfaketime,
  # an LD_PRELOAD: not in the sanitizer builds, whose runtime must load first).
  if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
    add_test(NAME cli.wall_clock_jump COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/wall_clock_jump.sh ${TOOLS} ${TMP}/wall-clock)
    set_tests_properties(cli.wall_clock_jump PROPERTIES TIMEOUT 300 ENVIRONMENT "${EGL_TEST_ENV}")
  endif()

  add_test(NAME cli.run_example_config COMMAND ${CLI} 0 "1 frames displayed" ${TOOLS} run --config ${PROJECT_SOURCE_DIR}/systemd/eriface.toml.example --display none --frames 1 --state-dir ${TMP}/example-state)
  set_tests_properties(cli.run_example_config PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")
  add_test(NAME systemd.unit COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd/check_unit.sh ${PROJECT_SOURCE_DIR}/systemd/eriface.service $<TARGET_FILE:eriface> 2.0)

  # Models and datasets.
  set(BIN $<TARGET_FILE:eriface>)
  set(MODEL ${PROJECT_SOURCE_DIR}/models/default.erim)
  set(TMP ${CMAKE_CURRENT_BINARY_DIR}/cli-tmp)
  cli_test(model_info 0 "SVR .epsilon, RBF.: [0-9]+ groups" model info ${MODEL})
  # The device's budget for the shipped model: at most 8 MB (8,000,000 bytes).
  add_test(NAME house.default_model_within_8mb COMMAND bash -c "test $(stat -c %s ${MODEL}) -le 8000000")
  cli_test(model_bad_magic 2 "bad_magic.erim: wrong magic" model info ${DATA}/bad_magic.erim)
  cli_test(model_missing 2 "cannot open the model file" model info ${DATA}/nope.erim)
  # Inputs must be regular files: a device or a folder is a clear error, not a hang.
  cli_test(model_is_a_device 2 "/dev/zero: not a regular file .a device, socket or pipe.; give the model file itself" model info /dev/zero)
  cli_test(run_model_is_a_folder 2 "not a regular file .a directory.; give the model file itself" run --model ${DATA} --display none --frames 1)
  add_test(NAME cli.model_truncated COMMAND ${CLI} 2 "truncated.erim: CRC mismatch" bash -c
           "mkdir -p ${TMP} && head -c 20000 ${MODEL} > ${TMP}/truncated.erim && ${BIN} model info ${TMP}/truncated.erim")
  add_test(NAME cli.model_corrupt COMMAND ${CLI} 2 "corrupt.erim: CRC mismatch" bash -c
           "mkdir -p ${TMP} && cp ${MODEL} ${TMP}/corrupt.erim && printf 'XXXX' | dd of=${TMP}/corrupt.erim bs=1 seek=5000 conv=notrunc 2>/dev/null && ${BIN} model info ${TMP}/corrupt.erim")
  tools_test(train_theta_count 2 "--theta takes one value or 5 .upper face, upper face flow, lower face, mouth, mouth flow., not 2" train --data ${DATA}/nope --out ${TMP}/x.erim --theta 0.9,0.9)
  tools_test(train_linear_faps_unknown 2 "--linear-faps: '99' is not a trained FAP" train --data ${DATA}/nope --out ${TMP}/x.erim --linear-faps 12,99)
  tools_test(train_residual_share_bad 2 "--residual-share: '12:2' is not FAP:SHARE" train --data ${DATA}/nope --out ${TMP}/x.erim --residual-share 31:0.5,12:2)
  tools_test(train_residual_share_twice 2 "--residual-share: FAP 31 is given twice" train --data ${DATA}/nope --out ${TMP}/x.erim --residual-share 31:0.5,31:0.75)
  # The default share names brows a --faps list leaves out: it applies to the FAPs trained
  # (the run gets as far as the missing data), while a share the user gives must name them.
  tools_test(train_residual_share_default_with_faps 2 "${DATA}/nope" train --data ${DATA}/nope --out ${TMP}/x.erim --faps 12,13)
  tools_test(train_residual_share_untrained 2 "--residual-share: '31:0.5' is not FAP:SHARE" train --data ${DATA}/nope --out ${TMP}/x.erim --faps 12,13 --residual-share 31:0.5)
  tools_test(train_svr_samples_count 2 "--svr-samples takes one value or 3 .upper face flow, lower face, mouth flow., not 2" train --data ${DATA}/nope --out ${TMP}/x.erim --svr-samples 500,600)
  tools_test(label_teacher_missing 2 "nope.onnx: no such file .the Face Mesh V2 teacher" label --input ${DATA}/good.fap --teacher ${DATA}/nope.onnx --out ${TMP}/label)
  tools_test(label_teacher_not_onnx 2 "good.fap: OpenCV cannot read it as an ONNX network" label --input ${DATA}/good.fap --teacher ${DATA}/good.fap --out ${TMP}/label)
  tools_test(compare_unpaired 2 "give --truth and --labels in pairs" compare --truth ${DATA} --truth ${DATA} --labels ${DATA})
  tools_test(dataset_missing_labels 2 "labels.fap: missing" eval --model ${MODEL} --data ${DATA}/dataset-missing-labels)
  add_test(NAME cli.dataset_frame_count COMMAND ${CLI} 2 "labels.fap: 29 frames, but .*video.avi has 30" bash -c
           "rm -rf ${TMP}/ds ${TMP}/ds29 && ${TOOLS} synth --out ${TMP}/ds --frames 30 --seed 3 >/dev/null && ${TOOLS} synth --out ${TMP}/ds29 --frames 29 --seed 3 >/dev/null && cp ${TMP}/ds29/labels.fap ${TMP}/ds/ && ${TOOLS} eval --model ${MODEL} --data ${TMP}/ds")
  # Sequences load in parallel, but the error is the first bad folder's in the order given.
  # The landmark teacher lives in the shared data (ERIFACE_SHARED, default ../shared), not in
  # the project: this test is registered when configure finds it, and says so.
  set(MESH_TEACHER "${ERIFACE_SHARED}/models/teacher-mesh/face_landmarks_detector_fp32_cv46.onnx")
  if(EXISTS "${MESH_TEACHER}")
    add_test(NAME teacher.labels_a_synthetic_person COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/teacher/label_synthetic_person.sh
             ${TOOLS} ${MESH_TEACHER} ${TMP}/teacher-synth ${PROJECT_SOURCE_DIR}/models/default.erim)
    # synth renders through Mesa, whose driver's allocations LeakSanitizer cannot attribute.
    set_tests_properties(teacher.labels_a_synthetic_person PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")
  else()
    message(STATUS "teacher.labels_a_synthetic_person: not registered (${MESH_TEACHER} is missing)")
  endif()
  # A meta.json whose eye entry is not [x, y] or not numbers: a clear error, no crash.
  set(SETJSON ${CMAKE_CURRENT_SOURCE_DIR}/support/set_json.py)
  foreach(bad "[]" "null" "\"x\"" "[1]")
    string(MAKE_C_IDENTIFIER "${bad}" id)
    add_test(NAME cli.dataset_bad_eye_entry${id} COMMAND ${CLI} 2 "meta.json: frame 3's eye_left is not .x, y." bash -c
             "rm -rf ${TMP}/ds-eyes${id} && ${TOOLS} synth --out ${TMP}/ds-eyes${id} --frames 30 --seed 3 >/dev/null && ${SETJSON} ${TMP}/ds-eyes${id}/meta.json frames.3.eye_left '${bad}' && ${TOOLS} eval --model ${MODEL} --data ${TMP}/ds-eyes${id} --align oracle")
    set_tests_properties(cli.dataset_bad_eye_entry${id} PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")
  endforeach()
  add_test(NAME cli.dataset_first_error_in_order COMMAND ${CLI} 2 "dataset-missing-labels/labels.fap: missing" bash -c
           "rm -rf ${TMP}/ds-ok && ${TOOLS} synth --out ${TMP}/ds-ok --frames 30 --seed 3 >/dev/null && ${TOOLS} eval --model ${MODEL} --data ${TMP}/ds-ok --data ${DATA}/dataset-missing-labels --data ${DATA}/nope --data ${TMP}/ds-ok")
  set_tests_properties(cli.dataset_frame_count cli.dataset_first_error_in_order PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}")
  # Train, report and evaluate end to end on two short synthetic sequences.
  add_test(NAME cli.train_eval COMMAND ${CLI} 0 "\"mean_r\"" bash -c
           "rm -rf ${TMP}/tr && for s in 31 32; do ${TOOLS} synth --out ${TMP}/tr/s$s --frames 96 --seed $s >/dev/null || exit 3; done && ${TOOLS} train --data ${TMP}/tr/s31 --data ${TMP}/tr/s32 --out ${TMP}/tr/m.erim --report ${TMP}/tr/report --svr-samples 150 && test -s ${TMP}/tr/report/index.html && test -s ${TMP}/tr/report/eigenvalues.png && ${TOOLS} model info ${TMP}/tr/m.erim && ${TOOLS} eval --model ${TMP}/tr/m.erim --data ${TMP}/tr/s31 --json")
  set_tests_properties(cli.train_eval PROPERTIES ENVIRONMENT "${EGL_TEST_ENV}" TIMEOUT 900)

  # House rules a contributor can run: the formatting and the length of functions.
  add_test(NAME house.clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
  add_test(NAME house.function_length COMMAND python3 ${PROJECT_SOURCE_DIR}/scripts/check-function-length.py)

  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_render bench/bench_render.cpp)
    target_link_libraries(bench_render PRIVATE eriface_render eriface_avatar benchmark::benchmark)
    if(EXISTS "${VALID_AVATAR}")
      target_compile_definitions(bench_render PRIVATE ERIFACE_VALID_AVATAR="${VALID_AVATAR}")
    endif()
    add_executable(bench_vision bench/bench_vision.cpp)
    target_link_libraries(bench_vision PRIVATE eriface_synth eriface_cascade eriface_core benchmark::benchmark)
    target_compile_definitions(bench_vision PRIVATE ERIFACE_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/default.erim")
  endif()
endif()

# The soak (scripts/soak.sh): four minutes of the pipeline on the synthetic camera with a
# recalibration every minute, alone in ctest (its frame rate is checked; the render may drop 5 %
# and the vision thread 0.2 % there, as the host is shared and renders on the CPU, every frame
# still shown or counted); the hour-long
# run is the script's default, outside the test command. Not in the sanitizer builds: it
# checks the real-time rate, which their instrumentation changes (their tests run the same
# pipeline for its memory errors).
if(TARGET eriface-tools AND NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_test(NAME soak.four_minutes COMMAND ${PROJECT_SOURCE_DIR}/scripts/soak.sh 240 ${CMAKE_CURRENT_BINARY_DIR}/soak)
  set_tests_properties(soak.four_minutes PROPERTIES LABELS soak RUN_SERIAL TRUE TIMEOUT 900
                       ENVIRONMENT "ERIFACE_TOOLS=$<TARGET_FILE:eriface-tools>;MAX_RENDER_DROPS_PER_MILLE=50;MAX_VISION_DROPS_PER_MILLE=2;LATENCY_P99_SLACK=3")
endif()
