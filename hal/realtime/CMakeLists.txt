# rowfeed_hal_realtime: the wall-clock scan clock (Boost.Asio steady_timer).
find_package(Boost REQUIRED)
file(GLOB RT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_hal_realtime STATIC ${RT_SOURCES})
target_include_directories(rowfeed_hal_realtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_hal_realtime PUBLIC rowfeed_common rowfeed_hal Boost::boost Threads::Threads)
