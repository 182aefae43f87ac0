# Offline training (float PCA with Eigen, libsvm SVR): linked by the eriface tools only.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_library(LIBSVM_LIBRARY NAMES svm REQUIRED)
add_library(eriface_train STATIC trainer.cpp reduce.cpp)
target_include_directories(eriface_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_train PUBLIC eriface_core Eigen3::Eigen ${LIBSVM_LIBRARY})
