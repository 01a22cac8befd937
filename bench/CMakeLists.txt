# Benchmarks (not tests): ns per call, medians of repeated runs.
# Each layer adds its own bench program here, one line each.
