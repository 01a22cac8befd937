# CANopen over SocketCAN (issue 5): transports, CiA 301 master, CiA 402,
# the slave side (object dictionary, SDO server) and the drive simulator.
file(GLOB PRS_CAN_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
list(REMOVE_ITEM PRS_CAN_SRC ${CMAKE_CURRENT_SOURCE_DIR}/drivesim_main.c)
add_library(prs_can STATIC ${PRS_CAN_SRC})
target_include_directories(prs_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(prs_can PUBLIC prs_core ${MATH_LIB})
if(TARGET prs_sim)
  target_link_libraries(prs_can PUBLIC prs_sim)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/drivesim_main.c)
  add_executable(prsh-drivesim drivesim_main.c)
  target_link_libraries(prsh-drivesim PRIVATE prs_can)
endif()
