# rowfeed_dem: the reduced DEM plug model (particles in one tray cell, needles as capsules).
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_dem STATIC ${DEM_SOURCES})
target_include_directories(rowfeed_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_dem PUBLIC rowfeed_common rowfeed_plant nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads)
# -fno-math-errno and -fno-trapping-math let sqrt inline and pair_kernel() vectorise (values
# unchanged: they drop errno and the assumption that a floating-point exception traps);
# -ffp-contract=off: no fused multiply-add, so a run gives the same bits on any x86-64.
target_compile_options(rowfeed_dem PRIVATE -O3 -fno-math-errno -fno-trapping-math -ffp-contract=off)
