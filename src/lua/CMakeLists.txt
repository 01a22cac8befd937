# Lua bindings: one file per module (l<module>.c), assembled by lprs.c into
# `prs`. Sources are listed (one way to list sources in every folder), and
# the layers the bindings reach are stated, not guessed.
add_library(prs_lua STATIC
  lprs.c         # the prs module, lazy loader of lua/prs, the doc registry
  lopts.c        # option tables and errors, the one reader
  ltable.c       # result tables, class metatables, callable modules
  lintr.c        # Ctrl-C parking around protected pushes, cancel checks
  lmat.c         # prs.mat
  lmodel.c       # prs.model
  lprofile.c     # prs.profile
  lcheck.c       # m:check, p:check
  lsim.c         # prs.sim: runs, bandwidth, frequency response
  lplant.c       # prs.plant: the simulated machine
  llog.c llog_derive.c llog_meta.c llog_compare.c llog_limits.c llog_schema.c  # prs.log
  lcan.c lcan_sdo.c lcan_nmt.c lcan_pdo.c lcan_drive.c lcan_candump.c  # prs.can
  ldrivesim.c    # prs.drivesim
  lrig.c lrig_report.c  # prs.rig
  lcalib.c lcalib_kinematic.c lcalib_design.c lcalib_file.c lcalib_measure.c  # prs.calib
  lident.c       # prs.ident
  lopt.c         # prs.opt
  lprogress.c)   # prs.progress: the one progress line of long work
target_include_directories(prs_lua PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_lua PUBLIC prs_core prs_sim prs_can prs_drivesim prs_rig prs_calib prs_ident prs_plant_file prs_opt
                      PkgConfig::LUA prs_interrupt)
