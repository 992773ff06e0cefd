# fflight: OpenGL fixed-function per-vertex lighting as a service (OpenCL on PoCL).
cmake_minimum_required(VERSION 3.25)
project(fflight VERSION 1.0.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(FFLIGHT_BUILD_TESTS "Build the Catch2 tests" ON)
option(FFLIGHT_BUILD_BENCH "Build the benchmarks (Google Benchmark)" ON)
option(FFLIGHT_MESA_TESTS "Build the test against Mesa's OpenGL (OSMesa)" ON)
option(FFLIGHT_WERROR "Treat warnings as errors" OFF)

find_package(OpenCL REQUIRED)
find_package(glm REQUIRED)
find_package(Boost 1.81 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(simdjson REQUIRED)
find_package(Threads REQUIRED)

# Warnings for our own targets only.
add_library(fflight_warnings INTERFACE)
target_compile_options(fflight_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                  -Wno-sign-conversion)
if(FFLIGHT_WERROR)
  target_compile_options(fflight_warnings INTERFACE -Werror)
endif()

add_subdirectory(kernels)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(client)

if(FFLIGHT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FFLIGHT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
