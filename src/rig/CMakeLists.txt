# The rig: the three-axis machine over CANopen — real-time loop, safety,
# recording. Sits on src/can (master, CiA 402), src/sim (profiles, checks,
# logs) and src/core.
find_package(Threads REQUIRED)
file(GLOB PRS_RIG_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(prs_rig STATIC ${PRS_RIG_SRC})
target_include_directories(prs_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_rig PUBLIC prs_core Threads::Threads ${MATH_LIB})
foreach(lib prs_sim prs_can)
  if(TARGET ${lib})
    target_link_libraries(prs_rig PUBLIC ${lib})
  endif()
endforeach()
