add_subdirectory(physics)
add_subdirectory(expert)
add_subdirectory(harness)
add_subdirectory(cli)
