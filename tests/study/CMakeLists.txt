# tests of studies and optimisation (issue 14): designs, prs.opt, shards,
# resumption, GNU parallel and a real one-node Slurm (77 = skipped: not root,
# or the tool is not installed). The Slurm test starts its own munged,
# slurmctld and slurmd (private ports, state and pid files) and stops them.
add_test(NAME study_designs COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/designs.lua)
add_test(NAME study_opt COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/opt.lua)
add_test(NAME study_plots COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/plots.lua ${CMAKE_CURRENT_BINARY_DIR})
foreach(mode shards resume parallel)
  add_test(NAME study_${mode} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_shards.sh $<TARGET_FILE:prsh> ${CMAKE_SOURCE_DIR} ${mode})
  set_tests_properties(study_${mode} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()
add_test(NAME study_ctrl_c COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_ctrl_c.sh $<TARGET_FILE:prsh> ${CMAKE_SOURCE_DIR})
set_tests_properties(study_ctrl_c PROPERTIES TIMEOUT 60)
# Slurm under ASan: the jobs are prsh runs, slow but fine; the daemons are
# Debian's. It runs in both builds; RUN_SERIAL because it owns two ports.
add_test(NAME study_slurm COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm.sh $<TARGET_FILE:prsh> ${CMAKE_SOURCE_DIR})
set_tests_properties(study_slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL ON)
# the tuner with --check, its output compared with doc/studies.md's block (the time aside)
add_test(NAME study_tune_gains COMMAND prsh ${CMAKE_CURRENT_SOURCE_DIR}/tune_gains_doc.lua $<TARGET_FILE:prsh>
  ${CMAKE_SOURCE_DIR}/scripts/tune_gains.lua ${CMAKE_SOURCE_DIR}/doc/studies.md)
set_tests_properties(study_tune_gains PROPERTIES TIMEOUT 300)
# doc/studies.md's sessions run and print what the page shows (tests/doc's runner)
add_test(NAME study_doc_sessions
  COMMAND $<TARGET_FILE:prsh> -E ${CMAKE_SOURCE_DIR}/tests/doc/sessions.lua $<TARGET_FILE:prsh> ${CMAKE_SOURCE_DIR}/doc/studies.md)
set_tests_properties(study_doc_sessions PROPERTIES TIMEOUT 120 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
