# tests of the shell: the real prsh binary driven on pipes (script runner)
# and on a pseudo-terminal (the prompt); the interrupt registry in-process;
# the install tree. Also the Lua-side library's tests (busted, run inside
# prsh so they see Lua 5.4 and the real prs) and its lint (luacheck).
foreach(t runner pty)
  add_executable(shell_test_${t} test_${t}.c)
  target_link_libraries(shell_test_${t} PRIVATE util)
  add_test(NAME shell_${t} COMMAND shell_test_${t} $<TARGET_FILE:prsh>)
  set_tests_properties(shell_${t} PROPERTIES TIMEOUT 120)
endforeach()
