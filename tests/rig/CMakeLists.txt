add_executable(test_rig_parts test_rig_parts.c)
target_link_libraries(test_rig_parts PRIVATE prs_rig)
add_test(NAME rig_parts COMMAND test_rig_parts)
add_executable(test_rig test_rig.c)
target_link_libraries(test_rig PRIVATE prs_rig)
add_test(NAME rig_virtual COMMAND test_rig)
add_test(NAME rig_lua_api COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/rig_api.lua)
# issue 11 on the virtual bus: protection read back, confirmed stops, recovery, stale feedback, one sampling
add_test(NAME rig_safety COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/rig_safety.lua)
# issue 13 item 2: prs.sim{cia402_timing = true} against its definition and the virtual rig (fit, lag)
add_test(NAME rig_sim_timing COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/rig_sim_timing.lua)
# The rig on a real kernel's SocketCAN: in a qemu VM (tests/vm/run-in-vm),
# prsh-drivesim on vcan0, Fig. 8 and an EMCY stop, the capture checked.
# Not in sanitizer builds: the emulated guest runs several times slower than
# the host already, and an ASan drive simulator can no longer answer SYNCs in
# time, which tests the emulation, not the rig.
if(TARGET prsh-drivesim AND NOT PRSH_SANITIZE)
  add_test(NAME vm_rig COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_rig.sh $<TARGET_FILE:prsh> $<TARGET_FILE:prsh-drivesim>
           ${CMAKE_CURRENT_BINARY_DIR}/vm_rig.out)
  # alone: a second VM on the same two cores would starve the emulated drives
  set_tests_properties(vm_rig PROPERTIES FIXTURES_REQUIRED vm_kernel TIMEOUT 300 LABELS vm RUN_SERIAL TRUE)
endif()
# Ctrl-C during rig:run at the real prompt (tmux): quick stop, log kept
add_test(NAME rig_ctrl_c COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ctrl_c.sh $<TARGET_FILE:prsh>)
set_tests_properties(rig_ctrl_c PROPERTIES TIMEOUT 120)
# SIGTERM, SIGHUP and SIGINT to a script during a rig run: quick stop, exit
# by the signal, the log up to the signal in $PRSH_RUN_DIR
add_test(NAME rig_signals COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/signals.sh $<TARGET_FILE:prsh>)
set_tests_properties(rig_signals PROPERTIES TIMEOUT 120)
add_executable(test_rig_safety test_rig_safety.c)
target_link_libraries(test_rig_safety PRIVATE prs_rig)
add_test(NAME rig_safety_c COMMAND test_rig_safety)
# the "nmt" stop: a drive taken out of NMT operational mid-run, judged by the simulator's state
add_executable(test_rig_nmt test_rig_nmt.c)
target_link_libraries(test_rig_nmt PRIVATE prs_rig)
add_test(NAME rig_nmt COMMAND test_rig_nmt)
# a machine standing outside a flexure limit may move back, and only back (white box: the limit lowered in place)
add_executable(test_rig_retreat test_rig_retreat.c)
target_link_libraries(test_rig_retreat PRIVATE prs_rig)
target_include_directories(test_rig_retreat PRIVATE ${PROJECT_SOURCE_DIR}/src/rig)
add_test(NAME rig_retreat COMMAND test_rig_retreat)
