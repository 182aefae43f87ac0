# The GPIO button (libgpiod), with its pure debounce.
add_library(eriface_gpio STATIC gpio_button.cpp)
target_include_directories(eriface_gpio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
string(REGEX MATCH "^[0-9]+" GPIOD_MAJOR "${GPIOD_VERSION}")
target_compile_definitions(eriface_gpio PRIVATE ERIFACE_GPIOD_MAJOR=${GPIOD_MAJOR})
target_link_libraries(eriface_gpio PUBLIC PkgConfig::GPIOD)
