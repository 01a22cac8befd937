# tests of the drive simulator: the master and the CiA 402 layer of
# src/can against the simulated drives on the virtual bus, and the
# scheduled fault injection.
add_executable(test_drivesim test_drivesim.c)
target_link_libraries(test_drivesim PRIVATE prs_drivesim)
add_test(NAME can_drivesim COMMAND test_drivesim)

# prsh-drivesim's own error paths (this kernel has no CAN: the open must fail naming the interface), and its options
# checked by the name tables
if(TARGET prsh-drivesim)
  add_test(NAME can_drivesim_cli COMMAND sh -c "out=$($<TARGET_FILE:prsh-drivesim> --bus socketcan:prsnocan0 2>&1); rc=$?; echo \"$out\"; [ $rc = 1 ] && echo \"$out\" | grep -q 'socketcan:prsnocan0' && { $<TARGET_FILE:prsh-drivesim> --bus socketcan:x --inject 2:boom 2>&1 | grep -q 'expected node:fault'; } && { $<TARGET_FILE:prsh-drivesim> --nodes 1,2 2>&1 | grep -q 'is required'; } && { $<TARGET_FILE:prsh-drivesim> --bus socketcan:x --opt colour=1 2>&1 | grep -q \"unknown option 'colour' (known: h \"; } && { $<TARGET_FILE:prsh-drivesim> --bus socketcan:x --coulomb -1 2>&1 | grep -q 'coulomb = -1 is outside 0..10'; } && { $<TARGET_FILE:prsh-drivesim> --bus socketcan:prsnocan0 --inject 1:sdo_late:300@1 2>&1 | grep -q 'socketcan:prsnocan0'; } && { $<TARGET_FILE:prsh-drivesim> --help | grep -q 'sdo_late (code = answer delay in ms'; }")
endif()

# the drive's own protection (issue 11): heartbeat consumer, 0x1029, 0x6007,
# RPDO deadline, 0x607D, sdo_late, a plant apart from the controller's model
add_executable(test_dsim_protection test_protection.c)
target_link_libraries(test_dsim_protection PRIVATE prs_drivesim)
add_test(NAME can_drivesim_protection COMMAND test_dsim_protection)

if(TARGET prsh)
  add_test(NAME can_drivesim_lua COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/test_dsim_lua.lua)
endif()

# issue 13: prsh-drivesim --plant FILE reads a plant file (an out-of-range value names file:line; a good one
# gets as far as the bus)
if(TARGET prsh-drivesim)
  add_test(NAME can_drivesim_plant_file COMMAND sh -c "d=$(mktemp -d); printf '[dynamic]\\naxis1.backlash = 9\\n' > $d/bad.cal; printf '[dynamic]\\naxis1.backlash = 0.01\\n[drive]\\nplant.seed = 7\\n' > $d/ok.cal; $<TARGET_FILE:prsh-drivesim> --plant $d/bad.cal --bus socketcan:x 2>&1 | grep -q 'bad.cal:2: axis1.backlash: backlash = 9 is outside 0..0.5' && $<TARGET_FILE:prsh-drivesim> --plant $d/ok.cal --bus socketcan:prsnocan0 2>&1 | grep -q 'socketcan:prsnocan0'; rc=$?; rm -rf $d; exit $rc")
endif()
