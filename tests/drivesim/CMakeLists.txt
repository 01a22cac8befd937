# tests of the drive simulator: the master and the CiA 402 layer of
# src/can against the simulated drives on the virtual bus, and the
# scheduled fault injection.
add_executable(test_drivesim test_drivesim.c)
target_link_libraries(test_drivesim PRIVATE prs_drivesim)
add_test(NAME can_drivesim COMMAND test_drivesim)
