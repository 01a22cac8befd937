# CANopen over SocketCAN (issue 5): transports, CiA 301 master, CiA 402,
# and the slave-side building blocks (object dictionary, SDO server). The
# protocol only: the simulated drives are src/drivesim.
file(GLOB PRS_CAN_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(prs_can STATIC ${PRS_CAN_SRC})
target_include_directories(prs_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_can PUBLIC prs_core ${MATH_LIB})
