add_executable(prsh main.c)
target_link_libraries(prsh PRIVATE prs_lua ${READLINE_LIB})
target_compile_definitions(prsh PRIVATE PRSH_LUA_DIR="${PRSH_LUA_SRC_DIR}")
