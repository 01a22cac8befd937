# The plant file (issue 13): a simulated machine saved and loaded in the
# machine's parameter-file format (the calibration file of src/calib), so a
# hidden "truth" can be handed to a test. Its own library because it sits on
# both the plant (prs_sim) and the file reader (prs_calib).
add_library(prs_plant_file STATIC plant_file.c)
target_include_directories(prs_plant_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_plant_file PUBLIC prs_sim prs_calib prs_core ${MATH_LIB})
set_target_properties(prs_plant_file PROPERTIES POSITION_INDEPENDENT_CODE ON)
