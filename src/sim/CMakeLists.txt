# The mechatronic simulation (issue 4): actuators (60), control (Fig. 6),
# the coupled/decoupled plant and time loop (Fig. 4), profiles and checks,
# frequency response, and the shared log type with its schema.
add_library(prs_sim STATIC
  actuator.c plant_core.c plant_stability.c controller.c  # (60), Fig. 4 (its step checked at init), Fig. 6
  plant.c plant_effects.c  # the simulated machine: one plant with its effects
  sim.c                    # the time loop of Fig. 4
  profile.c profile_csv.c  # set-point profiles; CSV replay
  check.c                  # pre-run checks
  freqresp.c freqresp_log.c  # bandwidth, swept sines
  log.c log_csv.c log_schema.c log_compare.c  # the log type, its file, its schema, compare kernels
  text_lines.c)            # the bounded line reader of every text file
target_include_directories(prs_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_sim PUBLIC prs_core ${MATH_LIB})
set_target_properties(prs_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The per-step hot path of a simulation (the plant's step and evaluation,
# the effects, the loops, the time loop): -O3 as in src/core, so that the
# default build (RelWithDebInfo, -O2) steps as fast as Release; and
# -fno-math-errno as there. Neither changes a result: C11 (-std=c11) keeps
# -ffp-contract=off, and errno is never read here.
set_source_files_properties(actuator.c plant_core.c plant.c controller.c sim.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno")
