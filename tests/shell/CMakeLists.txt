# tests of the shell: the real prsh binary driven on pipes (script runner)
# and on a pseudo-terminal (the prompt); the interrupt registry in-process;
# the install tree. Also the Lua-side library's tests (busted, run inside
# prsh so they see Lua 5.4 and the real prs) and its lint (luacheck).
find_package(Threads REQUIRED)
foreach(t runner pty plot_pty)
  add_executable(shell_test_${t} test_${t}.c)
  target_link_libraries(shell_test_${t} PRIVATE util)
  add_test(NAME shell_${t} COMMAND shell_test_${t} $<TARGET_FILE:prsh>)
  set_tests_properties(shell_${t} PROPERTIES TIMEOUT 120)
endforeach()
set_tests_properties(shell_plot_pty PROPERTIES SKIP_RETURN_CODE 77) # a plot on a tty returns (issue 10)

add_executable(shell_test_interrupt test_interrupt.c)
target_link_libraries(shell_test_interrupt PRIVATE prsh_shell Threads::Threads)
add_test(NAME shell_interrupt COMMAND shell_test_interrupt)
set_tests_properties(shell_interrupt PROPERTIES TIMEOUT 60)

add_test(NAME shell_terminate COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/terminate.sh $<TARGET_FILE:prsh>)
set_tests_properties(shell_terminate PROPERTIES TIMEOUT 60)

add_test(NAME shell_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(shell_install PROPERTIES TIMEOUT 60)

# Lua-side library (everything under lua/): busted specs in tests/lua, run
# inside prsh (Lua 5.4 + the real prs), and luacheck with the root .luacheckrc.
find_program(LUACHECK luacheck)
add_test(NAME lua_busted COMMAND $<TARGET_FILE:prsh> -E ${CMAKE_SOURCE_DIR}/tests/lua/run.lua -o TAP
         ${CMAKE_SOURCE_DIR}/tests/lua)
set_tests_properties(lua_busted PROPERTIES TIMEOUT 120 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/tests/lua)
if(LUACHECK)
  add_test(NAME lua_luacheck COMMAND ${LUACHECK} --no-color --config ${CMAKE_SOURCE_DIR}/.luacheckrc lua scripts)
  set_tests_properties(lua_luacheck PROPERTIES WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
else()
  add_test(NAME lua_luacheck COMMAND sh -c "echo 'luacheck not found: install Debian package lua-check (./dev does)'; exit 1")
endif()
