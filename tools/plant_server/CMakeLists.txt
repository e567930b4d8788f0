# rowfeed_plant_server: the simulated machine behind a libmodbus TCP server exposing the I/O
# map. `rowfeed plant-server` (its options, signals, the score file) is in cli/.
file(GLOB PLANT_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_plant_server STATIC ${PLANT_SERVER_SOURCES})
target_include_directories(rowfeed_plant_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_plant_server PUBLIC rowfeed_reports rowfeed_rig rowfeed_hal_modbus rowfeed_hal_sim
  rowfeed_hal rowfeed_common nlohmann_json::nlohmann_json)
