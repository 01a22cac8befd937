# The model library: pure computation, no I/O. One C++ unit (Eigen).
add_library(prs_core STATIC error.c params.c geometry.c kinematics.c jacobians.c dynamics.c linalg.cpp)
target_include_directories(prs_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_core PRIVATE Eigen3::Eigen PUBLIC ${MATH_LIB})
set_target_properties(prs_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The per-step hot path of a simulation (state update, dynamics): -O3
# unrolls its fixed 3- and 6-loops completely, and -fno-math-errno lets sqrt
# be one instruction. Neither changes a result: C11 (-std=c11) keeps
# -ffp-contract=off, and errno is never read here.
set_source_files_properties(kinematics.c jacobians.c dynamics.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno")
