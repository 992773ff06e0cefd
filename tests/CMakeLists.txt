# Catch2 (Debian's catch2 2.13) tests, one executable per area, registered
# with CTest and labelled by tag.
find_package(Catch2 2 REQUIRED)

# The tests' own code (assertion macros by the thousand, not the code under
# test) at -O1 with line tables only: GCC takes two to three times less to
# compile it than at RelWithDebInfo's -O2 -g, and more still under the
# sanitizers; stack traces keep their file and line. The libraries the tests
# link keep the build type's flags.
# The sanitizer trees take -O0 (scripts/sanitize.sh: GCC compiles an
# instrumented test_codec_json.cpp in 39 s at -O0 -g1, 65 s at -O1 -g1).
set(FFLIGHT_TEST_CODE_FLAGS "-O1;-g1" CACHE STRING "Compile flags of the tests' own code in optimized builds")
add_library(fflight_test_code INTERFACE)
target_compile_options(fflight_test_code INTERFACE "$<$<CONFIG:RelWithDebInfo,Release>:${FFLIGHT_TEST_CODE_FLAGS}>")

# Catch2's single header, nlohmann-json, GLM and the standard headers, parsed
# once for all the test files (GCC spent 4 s of each file's compile on them,
# 60 files) instead of once per file; catch_main.cpp, which defines
# CATCH_CONFIG_MAIN before it includes Catch2, parses its own.
if(FFLIGHT_PCH)
  add_library(fflight_test_pch OBJECT pch.cpp)
  target_link_libraries(fflight_test_pch PRIVATE fflight_core Catch2::Catch2 nlohmann_json::nlohmann_json
                                                 fflight_test_code fflight_warnings)
  target_precompile_headers(fflight_test_pch PRIVATE
    <catch2/catch.hpp> <nlohmann/json.hpp> <glm/glm.hpp>
    <algorithm> <array> <atomic> <chrono> <cmath> <cstdint> <cstdio> <cstring> <functional> <iostream> <map>
    <memory> <mutex> <optional> <random> <set> <sstream> <string> <string_view> <thread> <variant> <vector>)
endif()
# fflight_use_test_pch(TARGET...): the tests' precompiled headers in TARGET's files.
function(fflight_use_test_pch)
  if(FFLIGHT_PCH)
    foreach(target ${ARGN})
      target_precompile_headers(${target} REUSE_FROM fflight_test_pch)
    endforeach()
  endif()
endfunction()

add_library(fflight_test_main OBJECT catch_main.cpp)
target_link_libraries(fflight_test_main PUBLIC Catch2::Catch2 PRIVATE fflight_test_code)

add_library(fflight_test_support STATIC test_support.cpp)
target_link_libraries(fflight_test_support PUBLIC fflight_core Catch2::Catch2 fflight_test_code PRIVATE fflight_warnings)
target_include_directories(fflight_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
fflight_use_test_pch(fflight_test_support)

# A real fflightd for the tests that talk to one (server_process.hpp), built once.
add_library(fflight_test_server STATIC server_process.cpp)
target_link_libraries(fflight_test_server PUBLIC fflight_test_support fflight_client_lib PRIVATE fflight_warnings)
fflight_use_test_pch(fflight_test_server)

# fflight_test(NAME sources... [LIBS libs...] [ENV VAR=VALUE...]): every test
# gets FFLIGHTD and FFLIGHT_TEST_SOURCE_DIR, and ENV besides; its LABELS are
# the Catch2 tags its test_*.cpp sources use ("[server][limits]": server,
# limits), so `ctest -L server` runs the tests that carry the tag.
function(fflight_test name)
  cmake_parse_arguments(T "" "" "LIBS;ENV" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS} $<TARGET_OBJECTS:fflight_test_main>)
  target_link_libraries(${name} PRIVATE fflight_test_support Catch2::Catch2 fflight_warnings ${T_LIBS})
  fflight_use_test_pch(${name})
  add_test(NAME ${name} COMMAND ${name} --use-colour no)
  set(labels)
  foreach(source ${T_UNPARSED_ARGUMENTS})
    if(source MATCHES "^test_.*[.]cpp$")
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${source})
      file(STRINGS ${source} tag_lines REGEX "\"(\\[[a-z_]+\\])+\"")
      foreach(line IN LISTS tag_lines)
        string(REGEX MATCHALL "\"(\\[[a-z_]+\\])+\"" literals "${line}")
        foreach(literal IN LISTS literals)
          string(REGEX MATCHALL "[a-z_]+" tags "${literal}")
          list(APPEND labels ${tags})
        endforeach()
      endforeach()
    endif()
  endforeach()
  list(REMOVE_DUPLICATES labels)
  set(environment "FFLIGHTD=$<TARGET_FILE:fflightd>" "FFLIGHT_TEST_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}" ${T_ENV})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 LABELS "${labels}" ENVIRONMENT "${environment}")
endfunction()

fflight_test(test_reference test_reference.cpp)
fflight_test(test_benchmark_scene test_benchmark_scene.cpp)
fflight_test(test_opencl test_opencl.cpp test_opencl_slices.cpp LIBS fflight_kernel_layout)
fflight_test(test_validation test_validation.cpp)
fflight_test(test_scenes test_scenes.cpp LIBS fflight_kernel_layout)
fflight_test(test_scene_codec test_scene_codec.cpp)
fflight_test(test_codec_json test_codec_json.cpp test_codec_schedule.cpp)
fflight_test(test_codec_bulk test_codec_bulk.cpp)
fflight_test(test_codec_binary test_codec_binary.cpp test_codec_overload.cpp)
# The tests' whole-record comparison (record_compare.hpp), which the codec's and the fuzz targets' use.
fflight_test(test_record_compare test_record_compare.cpp)
fflight_test(test_frame_reader test_frame_reader.cpp)
fflight_test(test_stdio test_stdio.cpp)
add_dependencies(test_stdio fflightd)

# The CPU reference against Mesa's OpenGL (OSMesa), read back in feedback mode.
if(FFLIGHT_MESA_TESTS)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  fflight_test(test_mesa test_mesa.cpp LIBS PkgConfig::OSMESA)
  target_include_directories(test_mesa PRIVATE ${PROJECT_SOURCE_DIR}/bench)  # gl_fixed_function.hpp, shared with BM_mesa
endif()
fflight_test(test_server test_server.cpp test_server_schedule.cpp test_session_sections.cpp LIBS fflight_test_server)
add_dependencies(test_server fflightd)
# The hostile-input battery and the fault tests, against a real fflightd
# (what they share in test_hostile_support.hpp).
fflight_test(test_hostile_input test_hostile_input.cpp LIBS fflight_test_server)
add_dependencies(test_hostile_input fflightd)
fflight_test(test_hostile_faults test_hostile_faults.cpp LIBS fflight_test_server)
add_dependencies(test_hostile_faults fflightd)
# TLS end to end: three servers, certificates from scripts/make_test_certs.sh.
fflight_test(test_tls test_tls.cpp test_tls_stream.cpp LIBS fflight_test_server fflight_server_lib ENV "FFLIGHT=$<TARGET_FILE:fflight>")
add_dependencies(test_tls fflightd fflight)
# The hostile-input battery again over TLS (the same source, FFLIGHT_HOSTILE_OVER_TLS), with
# the handshake's and the records' own hostile input (test_hostile_tls.cpp).
fflight_test(test_hostile_tls test_hostile_input.cpp test_hostile_tls.cpp LIBS fflight_test_server)
target_compile_definitions(test_hostile_tls PRIVATE FFLIGHT_HOSTILE_OVER_TLS)
add_dependencies(test_hostile_tls fflightd)
fflight_test(test_mesh_io test_mesh_io.cpp LIBS fflight_client_lib)
# test_plot reads the plots back with libpng; test_rate_sweep's JSON with nlohmann-json.
find_package(PNG REQUIRED)
fflight_test(test_client test_client_histogram.cpp test_client_light.cpp test_client_verify.cpp test_client_bench.cpp
  test_client_open_loop.cpp test_client_args.cpp test_client_scenes.cpp test_client_errors.cpp client_test_support.cpp
  test_job_mix.cpp test_bench_verdict.cpp test_arrival_schedule.cpp test_plot.cpp test_rate_sweep.cpp test_hdr_log.cpp
  test_spread.cpp test_client_scene_files.cpp
  LIBS fflight_test_server PNG::PNG nlohmann_json::nlohmann_json ENV "FFLIGHT=$<TARGET_FILE:fflight>")
add_dependencies(test_client fflightd fflight)
# The options tables of both programs and the dispatcher, without a server.
fflight_test(test_config test_config.cpp LIBS fflight_server_lib fflight_client_lib)
fflight_test(test_dispatcher test_dispatcher.cpp test_scheduling.cpp test_fairness.cpp test_overload.cpp
             test_deadline_timer.cpp)
# The server's metrics text and stats snapshot, without a server.
fflight_test(test_metrics test_metrics.cpp test_metrics_schedule.cpp test_retry_hint.cpp LIBS fflight_server_lib)
# The request handler without a transport: ops, ids and errors of its answers.
fflight_test(test_request_handler test_request_handler.cpp test_handler_schedule.cpp test_handler_overload.cpp)

# Bugs found by fuzzing and the sanitizers, as tests (and the fuzz targets:
# corpus replays here, libFuzzer binaries with FFLIGHT_FUZZ).
fflight_test(test_regressions test_regressions.cpp LIBS fflight_test_server)
add_dependencies(test_regressions fflightd)
add_subdirectory(fuzz)
# deploy/kubernetes/: kustomize renders it, its objects agree, and fflightd run
# as its Deployment says answers the probes, takes a job with the token and
# drains in time (no cluster here: see README.md, "On Kubernetes").
add_test(NAME kubernetes_manifests
  COMMAND ${PROJECT_SOURCE_DIR}/deploy/kubernetes/check.sh $<TARGET_FILE:fflightd> $<TARGET_FILE:fflight>)
