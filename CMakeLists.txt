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
option(FFLIGHT_FUZZ_REPLAYS "Build the tests that replay the fuzz corpora (test_fuzz_*)" ON)
option(FFLIGHT_WERROR "Treat warnings as errors" OFF)
# Precompiled headers for the files that parse the same big headers (the
# daemon's Boost.Asio, the tests' Catch2): GCC only, where they were measured.
option(FFLIGHT_PCH "Precompile the headers of the daemon's and the tests' files (GCC)" ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(FFLIGHT_PCH OFF)
endif()
# Instrumented builds (scripts/sanitize.sh, scripts/fuzz.sh), each in its own
# build directory: sanitizers for every target, e.g. "address,undefined" or
# "thread"; FFLIGHT_FUZZ builds tests/fuzz's libFuzzer targets (clang only),
# with the whole tree under ASan and UBSan and coverage-instrumented.
set(FFLIGHT_SANITIZE "" CACHE STRING "Sanitizers for every target (-fsanitize=...), e.g. address,undefined or thread")
option(FFLIGHT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; implies ASan and UBSan)" OFF)
if(FFLIGHT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FFLIGHT_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  if(NOT FFLIGHT_BUILD_TESTS)
    message(FATAL_ERROR "FFLIGHT_FUZZ needs FFLIGHT_BUILD_TESTS=ON (the fuzz targets live in tests/fuzz)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(FFLIGHT_SANITIZE)
  add_compile_options(-fsanitize=${FFLIGHT_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${FFLIGHT_SANITIZE})
  if(FFLIGHT_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # gcc warns at each of Asio's atomic_thread_fence (std_fenced_block), which
    # TSan does not model; Asio hands handlers between threads through its
    # scheduler's mutex, which TSan does see.
    add_compile_options(-Wno-tsan)
  endif()
endif()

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
