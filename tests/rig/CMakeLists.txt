add_executable(test_rig_parts test_rig_parts.c)
target_link_libraries(test_rig_parts PRIVATE prs_rig)
add_test(NAME rig_parts COMMAND test_rig_parts)
