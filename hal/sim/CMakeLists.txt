# rowfeed_hal_sim: the simulation backend, wiring the HAL interfaces to plant/.
file(GLOB HAL_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rowfeed_hal_sim STATIC ${HAL_SIM_SOURCES})
target_include_directories(rowfeed_hal_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_hal_sim PUBLIC rowfeed_common rowfeed_hal rowfeed_plant)
