# The mechatronic simulation (issue 4): actuators (60), control (Fig. 6),
# the coupled/decoupled plant and time loop (Fig. 4), profiles and checks,
# frequency response, and the shared log type. Every .c here joins prs_sim,
# so the log files (log.c, log_csv.c) need no edit of this file.
file(GLOB PRS_SIM_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(prs_sim STATIC ${PRS_SIM_SRC})
target_include_directories(prs_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_sim PUBLIC prs_core ${MATH_LIB})
set_target_properties(prs_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)
