# prs_opt: the maintained numerical libraries a study uses, behind a small C
# API (DESIGN.md): NLopt for optimisation (minimize.c), GSL's quasi-random
# sequences for designs (qrng.c). Debian: libnlopt-dev, libgsl-dev.
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
add_library(prs_opt STATIC minimize.c qrng.c)
target_include_directories(prs_opt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_opt PUBLIC prs_core PRIVATE PkgConfig::NLOPT PkgConfig::GSL)
