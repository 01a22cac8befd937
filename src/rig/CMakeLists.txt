# The rig: the three-axis machine over CANopen — real-time loop, safety,
# recording. Sits on src/can (master, CiA 402, transports), the drive
# simulator (rig_virtual.c only), src/sim (profiles, checks, logs) and
# src/core.
find_package(Threads REQUIRED)
add_library(prs_rig STATIC
  rig.c          # configuration, open/close, events
  rt_loop.c      # the real-time loop (audit this one for RT safety)
  rig_enable.c   # enable, PDO mapping, disable, homing
  rig_status.c   # status, pose, stop, fault injection
  rig_run.c      # the run and its checks
  rig_log.c      # the run's log: columns and metadata
  rig_virtual.c  # the transport; the virtual bus + drive simulator wiring
  rig_heartbeat.c # the host heartbeat thread of a real bus
  busload.c)     # the bus-load budget
target_include_directories(prs_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_rig PUBLIC prs_core prs_sim prs_can prs_drivesim Threads::Threads ${MATH_LIB})
