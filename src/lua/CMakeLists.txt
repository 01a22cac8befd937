# Lua bindings: one file per module, assembled by lprs.c into `prs`.
add_library(prs_lua STATIC lprs.c lmat.c lmodel.c)
target_include_directories(prs_lua PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_lua PUBLIC prs_core PkgConfig::LUA)
