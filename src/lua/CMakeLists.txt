# Lua bindings: one file per module (l<module>.c), assembled by lprs.c into
# `prs`. Every .c file here is part of the library; the C libraries of the
# other layers are linked when they exist.
file(GLOB PRS_LUA_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(prs_lua STATIC ${PRS_LUA_SRC})
target_include_directories(prs_lua PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_lua PUBLIC prs_core PkgConfig::LUA prs_interrupt)
target_link_libraries(prs_lua PUBLIC prs_calib) # prs.calib (lcalib.c)
foreach(lib prs_rig prs_sim prs_can prs_drivesim prs_opt)
  if(TARGET ${lib})
    target_link_libraries(prs_lua PUBLIC ${lib})
  endif()
endforeach()
