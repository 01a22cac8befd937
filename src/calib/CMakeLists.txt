# Calibration: the estimation engine (lsq.c over GSL, design.c), the
# kinematic error model and its identification (kinematic.c), the choice of
# poses inside the checked workspace (kdesign.c, uses prs_check from
# prs_sim) and the calibration file (calfile.c).
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
add_library(prs_calib STATIC lsq.c design.c kinematic.c kdesign.c calfile.c)
target_include_directories(prs_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_calib PUBLIC prs_core prs_sim PRIVATE PkgConfig::GSL ${MATH_LIB})
set_target_properties(prs_calib PROPERTIES POSITION_INDEPENDENT_CODE ON)
