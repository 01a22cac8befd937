# Estimation: weighted nonlinear least squares with identifiability
# (lsq.c, over GSL), used by kinematic calibration.
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
add_library(prs_calib STATIC lsq.c design.c)
target_include_directories(prs_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_calib PUBLIC prs_core PRIVATE PkgConfig::GSL ${MATH_LIB})
