# The model library: pure computation, no I/O. One C++ unit (Eigen).
add_library(prs_core STATIC error.c params.c geometry.c kinematics.c jacobians.c dynamics.c linalg.cpp)
target_include_directories(prs_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_core PRIVATE Eigen3::Eigen PUBLIC ${MATH_LIB})
set_target_properties(prs_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
