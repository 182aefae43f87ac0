# core: portable C++20 that computes; no OS calls, no third-party libraries.
add_library(eriface_core STATIC
  fap/fap_table.cpp
  fap/fap_frame.cpp
  fap/fap_file.cpp
  fap/expressions.cpp
  face/mesh.cpp
  face/face_def_table.cpp
  face/avatar.cpp
  face/morph_schemes.cpp
  face/point_rig.cpp
  face/avatar_fdps.cpp
  face/avatar_head.cpp
  face/avatar_parts.cpp
  face/avatar_shape.cpp
  face/avatar_tables.cpp
  synth/synth_script.cpp
  eri/canonical.cpp
  eri/eri.cpp
  eri/model.cpp
  eri/engine.cpp
  eri/calibration_file.cpp
  eri/flow.cpp
  eri/frame_input.cpp
  eri/personal.cpp
  detect/lbp_detector.cpp
  detect/eyes.cpp
  detect/face_tracker.cpp
  detect/registration.cpp
  detect/face_aligner.cpp
  pipeline/calibration.cpp
  pipeline/vision_stage.cpp
  pipeline/prompt.cpp
  pipeline/enrollment.cpp
  teacher/mesh_faps.cpp
)
target_include_directories(eriface_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The allocation counter replaces global operator new: its own library, linked only into
# the programs and the tests that count.
add_library(eriface_alloc_count STATIC util/alloc_count.cpp)
target_include_directories(eriface_alloc_count PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
if(NOT ERIFACE_CORE_ONLY)
  add_subdirectory(train)
  add_subdirectory(enroll)
endif()
# The fixed-point kernels are written to auto-vectorise; -O3 turns the vectoriser fully on.
set_source_files_properties(eri/engine.cpp eri/eri.cpp eri/canonical.cpp eri/flow.cpp PROPERTIES COMPILE_OPTIONS "-O3")
# Bit-exact with OpenCV's resize tables: no fused multiply-add in the coefficient maths.
set_source_files_properties(detect/lbp_detector.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=off")
