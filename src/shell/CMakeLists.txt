add_executable(prsh main.c)
target_link_libraries(prsh PRIVATE prs_lua ${READLINE_LIB})
