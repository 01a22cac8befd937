# The drive simulator (issue 9): simulated CiA 402 drives built from a
# CiA 301 slave (co_*.c), a CiA 402 drive state machine and the plant of
# the simulation layer. It sits on the protocol (prs_can) and on the
# physics (prs_sim), so neither of them has to know about the other.
add_library(prs_drivesim STATIC
  co_nmt.c co_hbconsumer.c co_emcy.c co_pdo.c
  drive_od.c cia402_drive.c physics.c inject.c drivesim.c)
target_include_directories(prs_drivesim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_drivesim PUBLIC prs_can prs_sim prs_core ${MATH_LIB})

# The simulated drives as a standalone process on a real CAN interface.
add_executable(prsh-drivesim drivesim_main.c)
target_link_libraries(prsh-drivesim PRIVATE prs_drivesim prs_plant_file)
