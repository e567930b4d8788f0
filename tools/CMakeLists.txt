# The one program, `rowfeed`. Its subcommands and the composition of a run live in the
# rowfeed_tools library (so that tests drive them too); main.cpp only dispatches.
file(GLOB TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM TOOL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
add_library(rowfeed_tools STATIC ${TOOL_SOURCES})
target_include_directories(rowfeed_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(rowfeed_tools PUBLIC ROWFEED_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
target_link_libraries(rowfeed_tools PUBLIC rowfeed_rig rowfeed_common rowfeed_sequences rowfeed_firmware rowfeed_hal_sim
  rowfeed_plant rowfeed_hal CLI11::CLI11 Threads::Threads)
target_link_libraries(rowfeed_tools PUBLIC rowfeed_hal_modbus rowfeed_hal_realtime)
# Line editing and history for `rowfeed step` on a terminal (Debian libedit-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(EDIT REQUIRED IMPORTED_TARGET libedit)
target_link_libraries(rowfeed_tools PUBLIC PkgConfig::EDIT)
if(TARGET rowfeed_dem)
  target_link_libraries(rowfeed_tools PUBLIC rowfeed_dem)
endif()

add_executable(rowfeed src/main.cpp)
target_link_libraries(rowfeed PRIVATE rowfeed_tools)
