# Dynamic identification (issue 13): the regressor of (59) + the rigid
# actuator (regressor.c), the base parameters (base.c, GSL pivoted QR), the
# excitation (excitation.c, NLopt through prs_opt, checked by prs_check),
# the estimation from logs (dynamic.c: periodic averaging + spectral
# differentiation with GSL's FFT, or GSL's zero-phase Gaussian filter;
# weighted least squares), the friction curve (friction.c) and the belt
# stiffness from a swept sine (kt.c, fitted with prs_calib's prs_lsq).
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
add_library(prs_ident STATIC regressor.c base.c dynamic.c excitation.c friction.c kt.c)
target_include_directories(prs_ident PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_ident PUBLIC prs_core prs_sim PRIVATE prs_opt prs_calib PkgConfig::GSL ${MATH_LIB})
set_target_properties(prs_ident PROPERTIES POSITION_INDEPENDENT_CODE ON)
