# The documentation's own tests: the generated API reference is not stale,
# and every ```prsh session shown in the README and doc/ runs and prints what
# the page shows. Both run the built prsh (the doc registry and the REPL are
# its own), so they are true for this build's bindings.
add_test(NAME doc_api
  COMMAND $<TARGET_FILE:prsh> -E ${CMAKE_SOURCE_DIR}/doc/gen_api.lua --check ${CMAKE_SOURCE_DIR}/doc/api.md)
set_tests_properties(doc_api PROPERTIES TIMEOUT 60 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})

add_test(NAME doc_sessions
  COMMAND $<TARGET_FILE:prsh> -E ${CMAKE_CURRENT_SOURCE_DIR}/sessions.lua $<TARGET_FILE:prsh>
          ${CMAKE_SOURCE_DIR}/README.md ${CMAKE_SOURCE_DIR}/doc/guide.md ${CMAKE_SOURCE_DIR}/doc/design.md
          ${CMAKE_SOURCE_DIR}/doc/testing.md ${CMAKE_SOURCE_DIR}/doc/calibration.md
          ${CMAKE_SOURCE_DIR}/doc/identification.md)
set_tests_properties(doc_sessions PROPERTIES TIMEOUT 300 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})

# The runner itself: its masks match (the first block of drift.md passes)
# and a drifted line is reported at its line (the second block fails).
add_test(NAME doc_sessions_selftest
  COMMAND $<TARGET_FILE:prsh> -E ${CMAKE_CURRENT_SOURCE_DIR}/sessions.lua $<TARGET_FILE:prsh>
          ${CMAKE_CURRENT_SOURCE_DIR}/drift.md)
set_tests_properties(doc_sessions_selftest PROPERTIES TIMEOUT 60
  PASS_REGULAR_EXPRESSION "ok [^\n]*drift.md:5 .*FAIL [^\n]*drift.md:21: after > 6[*]7.*1 mismatches")
