# tests of sim
# logs, comparison, plots (issue 4 items 5-7): C tests and the Lua specs of tests/lua/log*_spec.lua
foreach(t log log_compare)
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE prs_sim)
endforeach()
add_test(NAME log_csv COMMAND test_log)
add_test(NAME log_compare COMMAND test_log_compare)
add_executable(test_log_lua test_log_lua.c)
target_link_libraries(test_log_lua PRIVATE prs_lua)
target_compile_definitions(test_log_lua PRIVATE PRSH_LUA_DIR="${PRSH_LUA_SRC_DIR}")
foreach(s log log_compare log_plot)
  add_test(NAME log_lua_${s} COMMAND test_log_lua ${CMAKE_SOURCE_DIR}/tests/lua/${s}_spec.lua)
endforeach()
