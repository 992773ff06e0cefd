# Catch2 (Debian's catch2 2.13) tests, one executable per area, registered
# with CTest and labelled by tag.
find_package(Catch2 2 REQUIRED)

add_library(fflight_test_main OBJECT catch_main.cpp)
target_link_libraries(fflight_test_main PUBLIC Catch2::Catch2)

add_library(fflight_test_support STATIC test_support.cpp)
target_link_libraries(fflight_test_support PUBLIC fflight_core Catch2::Catch2 PRIVATE fflight_warnings)
target_include_directories(fflight_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# fflight_test(NAME sources... [LIBS libs...])
function(fflight_test name)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS} $<TARGET_OBJECTS:fflight_test_main>)
  target_link_libraries(${name} PRIVATE fflight_test_support Catch2::Catch2 fflight_warnings ${T_LIBS})
  add_test(NAME ${name} COMMAND ${name} --use-colour no)
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 ENVIRONMENT
    "FFLIGHTD=$<TARGET_FILE:fflightd>;FFLIGHT_TEST_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}")
endfunction()

fflight_test(test_reference test_reference.cpp)
fflight_test(test_opencl test_opencl.cpp LIBS fflight_kernel_layout)
fflight_test(test_validation test_validation.cpp)
fflight_test(test_codec test_codec.cpp)
fflight_test(test_frame_reader test_frame_reader.cpp)
fflight_test(test_stdio test_stdio.cpp)
add_dependencies(test_stdio fflightd)

# The CPU reference against Mesa's OpenGL (OSMesa), read back in feedback mode.
if(FFLIGHT_MESA_TESTS)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  fflight_test(test_mesa test_mesa.cpp LIBS PkgConfig::OSMESA)
endif()
fflight_test(test_server test_server.cpp server_process.cpp LIBS fflight_client_lib)
add_dependencies(test_server fflightd)
# The hostile-input battery and the fault tests, against a real fflightd.
fflight_test(test_hostile test_hostile.cpp server_process.cpp LIBS fflight_client_lib)
add_dependencies(test_hostile fflightd)
fflight_test(test_mesh_io test_mesh_io.cpp LIBS fflight_client_lib)
fflight_test(test_client test_client.cpp server_process.cpp LIBS fflight_client_lib)
add_dependencies(test_client fflightd fflight)
set_tests_properties(test_client PROPERTIES ENVIRONMENT "FFLIGHTD=$<TARGET_FILE:fflightd>;FFLIGHT=$<TARGET_FILE:fflight>")

# Bugs found by fuzzing and the sanitizers, as tests (and the fuzz targets:
# corpus replays here, libFuzzer binaries with FFLIGHT_FUZZ).
fflight_test(test_regressions test_regressions.cpp server_process.cpp LIBS fflight_client_lib)
add_dependencies(test_regressions fflightd)
add_subdirectory(fuzz)
