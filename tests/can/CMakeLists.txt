# tests of can: protocol units against byte-exact frames, the virtual-bus
# integration with the drive simulator, SocketCAN, the Lua API, the fuzzer.
foreach(t transport proto master sdo_value robust)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_can_${t}.c)
    add_executable(test_can_${t} test_can_${t}.c)
    target_link_libraries(test_can_${t} PRIVATE prs_can)
    add_test(NAME can_${t} COMMAND test_can_${t})
  endif()
endforeach()
if(TARGET prsh)
  add_test(NAME can_lua COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/test_can_lua.lua)
  add_test(NAME can_events COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/test_can_events.lua)
  add_test(NAME can_candump COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/test_candump.lua)
  add_test(NAME can_emcy_texts COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/test_emcy_texts.lua ${CMAKE_SOURCE_DIR})
  add_test(NAME can_demo COMMAND prsh ${CMAKE_SOURCE_DIR}/scripts/can_demo.lua)
endif()
# the SocketCAN program: full mode runs in the qemu VM (tests/vm) on vcan0;
# here only the "interface missing" mode can run.
add_executable(test_socketcan test_socketcan.c)
target_link_libraries(test_socketcan PRIVATE prs_can)
add_test(NAME can_socketcan_missing COMMAND test_socketcan --missing prsnocan0)
# prsh against prsh-drivesim over the real kernel's SocketCAN, in the qemu VM
# of tests/vm (label vm: `ctest -L vm`).
if(TARGET prsh AND TARGET prsh-drivesim)
  add_test(NAME can_vm_drivesim COMMAND ${CMAKE_SOURCE_DIR}/tests/vm/run-in-vm --timeout 150 --smp 2 --out ${CMAKE_CURRENT_BINARY_DIR}/vm_drivesim.out
           --with $<TARGET_FILE:prsh> $<TARGET_FILE:prsh-drivesim> ${CMAKE_CURRENT_SOURCE_DIR}/vm_drivesim.lua
                  ${CMAKE_CURRENT_SOURCE_DIR}/vm_drivesim_guest.sh ${PRSH_LUA_SRC_DIR}
           -- sh ${CMAKE_CURRENT_SOURCE_DIR}/vm_drivesim_guest.sh $<TARGET_FILE:prsh> $<TARGET_FILE:prsh-drivesim> ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(can_vm_drivesim PROPERTIES FIXTURES_REQUIRED vm_kernel TIMEOUT 240 LABELS vm RUN_SERIAL TRUE)
endif()
