# platform: everything that touches the device or an OS library.
add_subdirectory(render)
add_subdirectory(synth)
add_subdirectory(detect)
add_subdirectory(source)
add_subdirectory(camera)
add_subdirectory(gpio)
add_subdirectory(display)
add_subdirectory(service)
