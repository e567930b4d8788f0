# rowfeed_plant: the simulated machine. Depends on nothing of firmware/.
file(GLOB PLANT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_plant STATIC ${PLANT_SOURCES})
target_include_directories(rowfeed_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_plant PUBLIC rowfeed_common nlohmann_json::nlohmann_json spdlog::spdlog
  Eigen3::Eigen)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dem/CMakeLists.txt)
  add_subdirectory(dem)
endif()
