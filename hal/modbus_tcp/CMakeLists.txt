# rowfeed_hal_modbus: the Modbus TCP backend (libmodbus client) and its I/O map.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
file(GLOB MODBUS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_hal_modbus STATIC ${MODBUS_SOURCES})
target_include_directories(rowfeed_hal_modbus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_hal_modbus PUBLIC rowfeed_common rowfeed_hal PkgConfig::LIBMODBUS)
