# systemd: sd_notify and the journal (libsystemd when found; no-ops otherwise); the
# Prometheus textfile format of the same statistics.
add_library(eriface_service STATIC service.cpp metrics.cpp)
target_include_directories(eriface_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
if(SYSTEMD_FOUND)
  target_compile_definitions(eriface_service PRIVATE ERIFACE_HAVE_SYSTEMD)
  target_link_libraries(eriface_service PRIVATE PkgConfig::SYSTEMD)
endif()
