# The model library: pure computation, no I/O. One C++ unit (Eigen).
add_library(prs_core STATIC error.c params.c geometry.c kinematics.c jacobians.c dynamics.c linalg.cpp)
target_include_directories(prs_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_core PRIVATE Eigen3::Eigen PUBLIC ${MATH_LIB})
set_target_properties(prs_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The per-step hot path of a simulation (state update, dynamics): -O3
# unrolls its fixed 3- and 6-loops completely, and -fno-math-errno lets sqrt
# be one instruction, -fno-trapping-math lets compares and selects be
# branch-free (no code here reads the floating-point exception flags; a
# state update 4 % faster). None changes a result: C11 (-std=c11) keeps
# -ffp-contract=off, and errno is never read here (a Fig. 8 log compared
# in hex, every column: identical).
set_source_files_properties(kinematics.c jacobians.c dynamics.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno;-fno-trapping-math")
