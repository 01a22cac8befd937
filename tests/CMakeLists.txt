# One folder per layer; each owns its CMakeLists.txt.
add_subdirectory(core)
add_subdirectory(shell)
add_subdirectory(can)
add_subdirectory(drivesim)
add_subdirectory(sim)
add_subdirectory(rig)
add_subdirectory(vm)
