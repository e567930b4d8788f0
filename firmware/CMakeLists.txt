# rowfeed_firmware: the PLC runtime. Sees the machine only through rowfeed_hal.
file(GLOB FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_firmware STATIC ${FIRMWARE_SOURCES})
target_include_directories(rowfeed_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_firmware PUBLIC rowfeed_common rowfeed_hal)
