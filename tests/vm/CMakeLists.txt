# tests of vm — real-kernel SocketCAN tests, each in its own qemu VM booted by
# run-in-vm (see README.md, "Real-kernel SocketCAN tests"). They are slow compared with unit tests
# (one boot each, ~6-10 s under TCG) and need qemu-system-x86, busybox-static,
# can-utils and the Debian kernel package (fetched once by the vm_kernel
# fixture), so they carry the label "vm": `ctest -L vm` / `ctest -LE vm`.
set(RUN_IN_VM ${CMAKE_CURRENT_SOURCE_DIR}/run-in-vm)

# Fetch (or find in the cache) the kernel once, before any VM test, so that
# two VM tests starting together on a fresh machine do not both download it
# and the download's time is not charged to a test's timeout.
add_test(NAME vm_fetch_kernel COMMAND ${RUN_IN_VM} --fetch)
set_tests_properties(vm_fetch_kernel PROPERTIES FIXTURES_SETUP vm_kernel TIMEOUT 600 LABELS vm)

# The harness itself: exit status, output and files both ways, quoting,
# timeouts and its error messages.
add_test(NAME vm_harness COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_harness.sh
         ${CMAKE_CURRENT_BINARY_DIR}/vm_harness.out)
add_test(NAME vm_harness_timeout COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_harness.sh --timeout
         ${CMAKE_CURRENT_BINARY_DIR}/vm_harness_timeout.out)
add_test(NAME vm_harness_errors COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_harness.sh --errors
         ${CMAKE_CURRENT_BINARY_DIR}/vm_harness_errors.out)

# candump -l of cansend/canplayer frames, compared byte-exact on the host.
add_test(NAME vm_smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_smoke.sh ${CMAKE_CURRENT_BINARY_DIR}/vm_smoke.out)

# The kernel's CAN_RAW promises, checked by a program that uses no prsh code.
add_executable(can_raw_probe can_raw_probe.c)
target_include_directories(can_raw_probe PRIVATE ${CMAKE_SOURCE_DIR}/tests)
add_test(NAME vm_can_raw COMMAND ${RUN_IN_VM} --timeout 60 --with $<TARGET_FILE:can_raw_probe>
         -- $<TARGET_FILE:can_raw_probe> vcan0)

set(vm_tests vm_harness vm_harness_timeout vm_smoke vm_can_raw)

# prsh itself on socketcan:vcan0: NMT and SDO (expedited upload, abort,
# timeout with the client's abort) against a scripted SDO server, with the
# kernel's capture compared to CiA 301 frames written by hand.
if(TARGET prsh)
  add_test(NAME vm_prsh_sdo COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_prsh_sdo.sh $<TARGET_FILE:prsh>
           ${PRSH_LUA_SRC_DIR} ${CMAKE_CURRENT_BINARY_DIR}/vm_prsh_sdo.out)
  list(APPEND vm_tests vm_prsh_sdo)
endif()

# The standalone drive simulator and prsh's master on vcan0: scan and the
# CiA 402 enable/disable sequence, checked on the kernel's capture. Not in a
# sanitizer build: a real-time simulator at -O0 with ASan under TCG answers
# SDOs seconds late (measured: none within 2 s), which tests the emulator.
if(TARGET prsh AND TARGET prsh-drivesim AND NOT PRSH_SANITIZE)
  add_test(NAME vm_drivesim COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_drivesim.sh $<TARGET_FILE:prsh-drivesim>
           $<TARGET_FILE:prsh> ${PRSH_LUA_SRC_DIR} ${CMAKE_CURRENT_BINARY_DIR}/vm_drivesim.out)
  list(APPEND vm_tests vm_drivesim)
endif()

# The drives' own protection (issue 11) in one boot: kill -9 of prsh, NMT
# stop all, link down/up, late SDO answers, judged from the captures
# (faults-check.lua). Serial: it measures reaction times against the clock.
if(TARGET prsh AND TARGET prsh-drivesim AND NOT PRSH_SANITIZE)
  add_test(NAME vm_faults COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm_faults.sh $<TARGET_FILE:prsh> $<TARGET_FILE:prsh-drivesim>
           ${CMAKE_CURRENT_BINARY_DIR}/vm_faults.out)
  set_tests_properties(vm_faults PROPERTIES FIXTURES_REQUIRED vm_kernel TIMEOUT 800 LABELS vm RUN_SERIAL TRUE)
endif()

# prsh's own socketcan transport on a real kernel (tests/can builds it).
if(TARGET test_socketcan)
  add_test(NAME vm_socketcan COMMAND ${RUN_IN_VM} --timeout 120 --with $<TARGET_FILE:test_socketcan>
           -- $<TARGET_FILE:test_socketcan> vcan0)
  list(APPEND vm_tests vm_socketcan)
endif()

set_tests_properties(${vm_tests} PROPERTIES FIXTURES_REQUIRED vm_kernel TIMEOUT 240 LABELS vm)
# (its "bad module" case copies the cached kernel, so it needs the fixture too)
set_tests_properties(vm_harness_errors PROPERTIES FIXTURES_REQUIRED vm_kernel TIMEOUT 180 LABELS vm)
