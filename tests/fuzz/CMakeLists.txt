# The Lua API battery (battery.lua): every function reachable from prs under
# bad arguments, one process per target, 10 s per target (a hang is a
# failure). Known failures in others' files are listed in xfail.txt.
add_test(NAME fuzz_battery COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/battery.sh $<TARGET_FILE:prsh> 10)
set_tests_properties(fuzz_battery PROPERTIES LABELS fuzz TIMEOUT 900)
