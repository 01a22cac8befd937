# CANopen over SocketCAN (issue 5): transports, CiA 301 master, CiA 402,
# and the slave-side building blocks (object dictionary, SDO server). The
# protocol only: the simulated drives are src/drivesim.
add_library(prs_can STATIC
  can_frame.c    # frame text, candump lines, prs_can_open's dispatch
  socketcan.c    # AF_CAN transport
  vbus.c         # the in-process virtual bus (lockstep)
  master.c sdo_master.c  # the CiA 301 master: NMT, SYNC, heartbeat, EMCY, events; its SDO client
  sdo_client.c   # one SDO transfer, client side (the protocol state machine)
  sdo_value.c    # SDO value codec (types, ranges)
  pdo.c          # PDO mapping and codec
  emcy.c         # EMCY texts and error register
  od.c           # object dictionary and SDO server (the slave side's building block)
  cia402.c       # CiA 402 host side: state machine, modes, homing, units
  describe.c)    # CANopen frame descriptions
target_include_directories(prs_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_can PUBLIC prs_core ${MATH_LIB})
