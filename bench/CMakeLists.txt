# Benchmarks (not tests): ns per call, medians of repeated runs.
# Each layer adds its own bench program here, one line each.
add_executable(prs_bench prs_bench.c)
target_link_libraries(prs_bench PRIVATE prs_lua)
add_executable(bench_log bench_log.c)
target_link_libraries(bench_log PRIVATE prs_sim) # logs: append, CSV, delay (bench/bench_log.c)
