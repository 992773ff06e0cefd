# Benchmarks (Google Benchmark, Debian's libbenchmark-dev) and the probe of
# the machine's limits they are read against. scripts/bench.sh runs them.
find_package(benchmark REQUIRED)

add_library(fflight_machine_probe STATIC machine_probe.cpp)
target_include_directories(fflight_machine_probe PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fflight_machine_probe PUBLIC Threads::Threads PRIVATE fflight_warnings)

# fflight_bench: the reference, the kernel (resident and with copies) and
# engine.run, for 1k..4M vertices x 1, 8, 64 lights; the coherent meshes
# (fflight_client_lib for the demo mesh).
add_executable(fflight_bench bench_lighting.cpp scalar_loop.cpp)
target_link_libraries(fflight_bench PRIVATE fflight_machine_probe fflight_core fflight_client_lib benchmark::benchmark Threads::Threads
                                            fflight_warnings)

# The Mesa baseline (BM_mesa*), when OSMesa is installed (libosmesa6-dev).
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(OSMESA IMPORTED_TARGET osmesa)
endif()
if(OSMESA_FOUND)
  target_sources(fflight_bench PRIVATE mesa_bench.cpp)
  target_link_libraries(fflight_bench PRIVATE PkgConfig::OSMESA)
  target_compile_definitions(fflight_bench PRIVATE FFLIGHT_BENCH_MESA=1)
else()
  message(STATUS "fflight_bench: no OSMesa (libosmesa6-dev): no BM_mesa rows")
endif()

# fflight_probe: prints the limits (--json for JSON).
add_executable(fflight_probe probe_main.cpp)
target_link_libraries(fflight_probe PRIVATE fflight_machine_probe Threads::Threads fflight_warnings)
