# rowfeed_hal: device interfaces, symbol table, addresses. No backend lives here.
file(GLOB HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_hal STATIC ${HAL_SOURCES})
target_include_directories(rowfeed_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_hal PUBLIC rowfeed_common nlohmann_json::nlohmann_json spdlog::spdlog)

# Backends, one library each, in sibling folders.
add_subdirectory(sim)
add_subdirectory(modbus_tcp)
add_subdirectory(realtime)
