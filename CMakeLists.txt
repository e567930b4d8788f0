cmake_minimum_required(VERSION 3.25)
project(rowfeed VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(ROWFEED_WERROR "Treat warnings as errors (on in CI)" OFF)
add_compile_options(-Wall -Wextra -Wpedantic)
if(ROWFEED_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Boost 1.74 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Layers: sequences -> firmware -> hal <- plant, all above common. Each is one library; the
# link graph is the layering: firmware does not link plant, plant does not link firmware or hal.
add_subdirectory(common)
add_subdirectory(hal)
add_subdirectory(plant)
add_subdirectory(firmware)
add_subdirectory(sequences)
add_subdirectory(rig)
add_subdirectory(tools)

include(CTest)
if(BUILD_TESTING)
  find_package(Catch2 2 REQUIRED)
  add_subdirectory(tests)
endif()
