# Files the program writes and the state it keeps: one durable atomic write for all of them.
add_library(eriface_storage STATIC storage.cpp)
target_include_directories(eriface_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(eriface_storage PUBLIC eriface_core)
