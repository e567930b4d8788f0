# rowfeed_cli: the command line. Each subcommand registers itself (cmd_*.cpp) and is its own
# composition root; it is a library so that its test (tests/tools) drives the subcommands too.
# main.cpp only dispatches. Nothing else links this library (checked in the top CMakeLists.txt).
file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
add_library(rowfeed_cli STATIC ${CLI_SOURCES})
target_include_directories(rowfeed_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(rowfeed_cli PUBLIC ROWFEED_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
target_link_libraries(rowfeed_cli PUBLIC rowfeed_stepper rowfeed_plant_server rowfeed_reports rowfeed_rig
  rowfeed_common rowfeed_sequences rowfeed_firmware rowfeed_hal_sim rowfeed_plant rowfeed_hal rowfeed_hal_modbus
  rowfeed_hal_realtime spdlog::spdlog CLI11::CLI11 Threads::Threads)
# Line editing and history for `rowfeed step` on a terminal (Debian libedit-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(EDIT REQUIRED IMPORTED_TARGET libedit)
target_link_libraries(rowfeed_cli PUBLIC PkgConfig::EDIT)
if(TARGET rowfeed_dem)
  target_link_libraries(rowfeed_cli PUBLIC rowfeed_dem)
endif()

add_executable(rowfeed src/main.cpp)
target_link_libraries(rowfeed PRIVATE rowfeed_cli)
# build/tools/rowfeed, where the README, scripts/ and the tests look for it.
set_target_properties(rowfeed PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools)
