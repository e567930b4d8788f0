# rowfeed_common: below every other library. The error type for refused configuration, file
# loading, the one checked JSON reader, and the nearest-name helper. Depends on nothing of RowFeed.
file(GLOB COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_common STATIC ${COMMON_SOURCES})
target_include_directories(rowfeed_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_common PUBLIC nlohmann_json::nlohmann_json)
