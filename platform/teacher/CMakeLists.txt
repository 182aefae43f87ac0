# The landmark teacher (MediaPipe Face Mesh V2 through OpenCV's DNN module): offline labels
# and evaluation for the tools program only; the kiosk never links it.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(eriface_teacher STATIC face_mesh.cpp head_pose.cpp)
target_include_directories(eriface_teacher PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_teacher PUBLIC eriface_core PkgConfig::OPENCV Eigen3::Eigen)
