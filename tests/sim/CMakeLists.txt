# tests of sim
# logs, comparison, plots (issue 4 items 5-7): C tests and the Lua specs of tests/lua/log*_spec.lua
foreach(t log log_compare log_bounds)
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE prs_sim)
endforeach()
# the readers end in bounded, linear time whatever the file (issue 10)
add_test(NAME log_bounds COMMAND test_log_bounds)
set_tests_properties(log_bounds PROPERTIES TIMEOUT 300)
add_test(NAME log_csv COMMAND test_log)
add_test(NAME log_compare COMMAND test_log_compare)
add_executable(test_log_lua test_log_lua.c)
target_link_libraries(test_log_lua PRIVATE prs_lua)
target_compile_definitions(test_log_lua PRIVATE PRSH_LUA_DIR="${PRSH_LUA_SRC_DIR}")
foreach(s log log_compare log_plot log_schema)
  add_test(NAME log_lua_${s} COMMAND test_log_lua ${CMAKE_SOURCE_DIR}/tests/lua/${s}_spec.lua)
endforeach()
# simulation core (issue 4 items 1-4, 8): actuators, control, plant, profiles, checks, bandwidth
# the coupled plant with a stiff belt at the default step: converges in h, matches RK4, or stops naming the step
foreach(t actuator control plant profile check run plant_effects fast belt)
  add_executable(test_sim_${t} test_sim_${t}.c)
  target_link_libraries(test_sim_${t} PRIVATE prs_sim)
  target_include_directories(test_sim_${t} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  add_test(NAME sim_${t} COMMAND test_sim_${t})
endforeach()
add_test(NAME sim_lua_api COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/sim_api.lua) # prs.sim, prs.profile, m:check from Lua
# other tools read the log CSV exactly (README.md, "The CSV file"); 77 = that tool is not installed here
foreach(tool gnuplot pandas octave)
  add_test(NAME log_read_${tool} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_log_readers.sh $<TARGET_FILE:prsh> ${tool})
  set_tests_properties(log_read_${tool} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
endforeach()
add_test(NAME sim_identify_kt COMMAND prsh ${CMAKE_SOURCE_DIR}/scripts/identify_kt.lua) # recovers a known kt or fails
foreach(s fig8 fig9)
  add_test(NAME sim_script_${s} COMMAND prsh ${CMAKE_SOURCE_DIR}/scripts/${s}.lua ${CMAKE_CURRENT_BINARY_DIR}/${s}) # the README's scripts run
endforeach()
add_test(NAME sim_script_bandwidth COMMAND prsh ${CMAKE_SOURCE_DIR}/scripts/bandwidth.lua ${CMAKE_CURRENT_BINARY_DIR}/bandwidth sweep=0) # sweep itself: sim_run
# issue 10: work limits, honest errors, workspace queries; Ctrl-C during long C calls
add_test(NAME sim_bounded COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/bounded.lua)
add_test(NAME sim_interrupt_long COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_interrupt_long.sh $<TARGET_FILE:prsh>)
set_tests_properties(sim_interrupt_long PROPERTIES TIMEOUT 120)
# issue 13: the plant separate from the model, its effects against their truths, sim = drive simulator, the plant file
add_test(NAME sim_plant_lua COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/plant.lua)
# issue 14 item 4: the fast mode's error against the exact mode (the bounds doc/guide.md states), metrics-only runs, into = L
add_test(NAME sim_fast_mode COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/fast_mode.lua)
# the exact mode stays where it was (issue 14 item 4): the encoder pose is prs_fk of s_enc at every row, and
# Fig. 8's log agrees with the reference of commit 6ff2805 to rounding (regenerate: test_sim_exact --write <csv>)
add_executable(test_sim_exact test_sim_exact.c)
target_link_libraries(test_sim_exact PRIVATE prs_sim)
target_include_directories(test_sim_exact PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(test_sim_exact PRIVATE FIXTURE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
add_test(NAME sim_exact COMMAND test_sim_exact)
