# rowfeed_reports: what a run writes and what is computed from runs: the trace recorder and
# its VCD/CSV/JSON Lines writers, pick records, the score JSON, SVG charts, statistics, the
# seed study, atomic file writes. No command line.
file(GLOB REPORTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_reports STATIC ${REPORTS_SOURCES})
target_include_directories(rowfeed_reports PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_reports PUBLIC rowfeed_rig rowfeed_firmware rowfeed_plant rowfeed_dem rowfeed_hal
  rowfeed_common nlohmann_json::nlohmann_json)
