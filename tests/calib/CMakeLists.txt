add_executable(test_lsq test_lsq.c)
target_link_libraries(test_lsq PRIVATE prs_calib ${MATH_LIB})
add_test(NAME calib_lsq COMMAND test_lsq)
