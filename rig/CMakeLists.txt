# rowfeed_rig: the composition of a run (configuration folder, world, backend, process image,
# binding, task). The tools and the scenario tests build their runs through it.
file(GLOB RIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_rig STATIC ${RIG_SOURCES})
target_include_directories(rowfeed_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_rig PUBLIC rowfeed_sequences rowfeed_firmware rowfeed_hal_sim rowfeed_hal_modbus
  rowfeed_plant rowfeed_dem rowfeed_hal Threads::Threads SQLite::SQLite3)
