# The prsh shell: the interrupt registry (a tiny C library with no Lua, for
# the rig to link), the shell library (everything but main, so tests can
# drive it in-process) and the executable; plus the install rules.
add_library(prs_interrupt STATIC interrupt.c)
target_include_directories(prs_interrupt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_library(prsh_shell STATIC cli.c repl.c input.c complete.c sigint.c paths.c)
target_include_directories(prsh_shell PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${READLINE_INCLUDE})
target_link_libraries(prsh_shell PUBLIC prs_lua prs_interrupt ${READLINE_LIB})
target_compile_definitions(prsh_shell PRIVATE
  PRSH_VERSION="${PROJECT_VERSION}"
  PRSH_LUA_SRC_DIR="${PRSH_LUA_SRC_DIR}"
  PRSH_LUA_INSTALL_DIR="${PRSH_LUA_INSTALL_DIR}"
  PRSH_BUILD_BIN_DIR="${CMAKE_CURRENT_BINARY_DIR}")

add_executable(prsh main.c)
target_link_libraries(prsh PRIVATE prsh_shell)
# Start-up: resolving libstdc++.so's symbols was 40% of `prsh -e ''` (4.2M
# -> 2.4M instructions under callgrind); the core only needs a little of it
# (Eigen), so link it statically. Not with the sanitizers, which interpose
# operator new/delete in the shared one.
if(NOT PRSH_SANITIZE)
  target_link_options(prsh PRIVATE -static-libstdc++ -static-libgcc)
endif()

install(TARGETS prsh RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PRSH_LUA_SRC_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/prsh/lua
        FILES_MATCHING PATTERN "*.lua")
if(EXISTS ${CMAKE_SOURCE_DIR}/scripts)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/scripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/prsh/scripts)
endif()
install(FILES ${CMAKE_SOURCE_DIR}/doc/prsh.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
