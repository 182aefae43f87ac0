# The personal model's fit (enrollment): Eigen's dense solvers, linked by both programs
# (the kiosk fits on the device). Header-only: no library is added to the kiosk's package.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(eriface_enroll STATIC personal_fit.cpp)
target_include_directories(eriface_enroll PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_enroll PUBLIC eriface_core Eigen3::Eigen)
