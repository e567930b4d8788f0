# rowfeed_sequences: the feeder's PLC programs and recipes, written on the runtime.
file(GLOB SEQ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_sequences STATIC ${SEQ_SOURCES})
target_include_directories(rowfeed_sequences PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_sequences PUBLIC rowfeed_common rowfeed_firmware)
