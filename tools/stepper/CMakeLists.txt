# rowfeed_stepper: the terminal stepper's engine (one command line in, its output out) on a
# simulated feeder run. Its front end, `rowfeed step` (line editing, the terminal), is in cli/.
file(GLOB STEPPER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rowfeed_stepper STATIC ${STEPPER_SOURCES})
target_include_directories(rowfeed_stepper PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rowfeed_stepper PUBLIC rowfeed_reports rowfeed_rig rowfeed_hal rowfeed_common)
