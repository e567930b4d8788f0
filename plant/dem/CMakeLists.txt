# rowfeed_dem: the reduced DEM plug model (particles in one tray cell, needles as capsules).
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_dem STATIC ${DEM_SOURCES})
target_include_directories(rowfeed_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_dem PUBLIC rowfeed_plant nlohmann_json::nlohmann_json
  PRIVATE rowfeed_hal Threads::Threads)
target_compile_options(rowfeed_dem PRIVATE -O3)
