# Fuzz targets of the request decoders and of validation (README.md here).
# Each builds two ways from the same source:
#   test_fuzz_<target>  a Catch2 test replaying the checked-in corpus and crash
#                       inputs (and mutations of them): part of every ctest run;
#   <target>            with FFLIGHT_FUZZ (clang), the libFuzzer binary that
#                       scripts/fuzz.sh runs.
set(FFLIGHT_FUZZ_TARGETS fuzz_json_request fuzz_binary_request fuzz_validate)

if(NOT FFLIGHT_FUZZ_REPLAYS AND NOT FFLIGHT_FUZZ)
  return()
endif()

add_library(fflight_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(fflight_fuzz_support PUBLIC fflight_core PRIVATE fflight_warnings fflight_test_code)
target_include_directories(fflight_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# record_compare.hpp, the tests' whole-record comparison.
target_include_directories(fflight_fuzz_support PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)

# FFLIGHT_FUZZ_REPLAYS=OFF (scripts/sanitize.sh's ASan tree) leaves the
# replays out where scripts/fuzz.sh runs the same corpora under ASan and UBSan.
foreach(target IN LISTS FFLIGHT_FUZZ_TARGETS)
  if(FFLIGHT_FUZZ_REPLAYS)
    fflight_test(test_${target} ${target}.cpp replay.cpp LIBS fflight_fuzz_support)
    target_compile_definitions(test_${target} PRIVATE FFLIGHT_FUZZ_TARGET="${target}")
  endif()
  if(FFLIGHT_FUZZ)
    add_executable(${target} ${target}.cpp)
    target_link_libraries(${target} PRIVATE fflight_fuzz_support fflight_warnings)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
