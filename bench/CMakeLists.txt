# Benchmarks (not tests): ns per call, medians of repeated runs.
# Each layer adds its own bench program here, one line each.
add_executable(prs_bench prs_bench.c)
target_link_libraries(prs_bench PRIVATE prs_lua)
add_executable(bench_log bench_log.c)
target_link_libraries(bench_log PRIVATE prs_sim) # logs: append, CSV, delay (bench/bench_log.c)
add_executable(sim_bench sim_bench.c)
target_link_libraries(sim_bench PRIVATE prs_sim) # simulation speed, Fig. 8 (bench/sim_bench.c)
add_executable(rig_bench rig_bench.c)
target_link_libraries(rig_bench PRIVATE prs_rig)
add_executable(can_bench can_bench.c)
target_link_libraries(can_bench PRIVATE prs_can prs_drivesim) # CANopen codecs, SDO, lockstep CSV loop against the drive simulator (bench/can_bench.c)
add_executable(calib_bench calib_bench.c)
target_link_libraries(calib_bench PRIVATE prs_calib) # kinematic calibration: identification speed (bench/calib_bench.c)
