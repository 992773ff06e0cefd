#!/usr/bin/env bash
# The test suite under the sanitizers, each build in its own directory:
#   build-asan/  AddressSanitizer + UndefinedBehaviorSanitizer (and
#                LeakSanitizer): the ctest suite but for what is said
#                below (test_mesa, the fuzz replays, long and timing cases);
#   build-tsan/  ThreadSanitizer: test_server, which drives a real fflightd
#                with many connections and threads; test_tls, the same
#                over TLS (handshakes, their timers, SIGHUP reloads beside
#                live sessions); test_hostile_tls, the hostile battery over
#                TLS (43 s under TSan here since the tests' oracle got cheap).
# Every instrumented process, the fflightd servers the tests start included,
# writes its reports to build-*/sanitizer-logs/; the run fails on any test
# failure and on any report there, so "passed" means zero reports.
#
#   scripts/sanitize.sh [asan|tsan]...   (default: both)
#
# PoCL, LLVM and Mesa are not instrumented; the suppressions in
# tests/sanitizers/ name only those libraries, each with its reason.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
kinds=("$@")
((${#kinds[@]})) || kinds=(asan tsan)
supp="$root/tests/sanitizers"

# gcc's sanitizer runtimes come with build-essential; named to be sure.
"$root/scripts/apt_install.sh" --with-project-packages libasan8 libubsan1 libtsan2

# No test_mesa: Mesa is not instrumented, and the CPU reference it checks
# runs here in test_reference and behind every other test. No test_fuzz_*:
# scripts/fuzz.sh replays the same corpora (and fuzzes on) under ASan+UBSan.
# FLAGS replace RelWithDebInfo's -O2 -g: GCC compiles the instrumented tree
# at -O1 with line tables (-g1) in half the time or less, and the reports
# keep their files and lines; -O1 is what ASan's documentation suggests.
# The tests' own code (assertions, not the code under test) at -O0.
configure_and_build() {  # DIR SANITIZERS FLAGS TARGET...
  local dir="$1" sanitizers="$2" flags="$3"
  shift 3
  cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="$flags -DNDEBUG" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$flags -DNDEBUG" \
    -DFFLIGHT_SANITIZE="$sanitizers" -DFFLIGHT_BUILD_BENCH=OFF -DFFLIGHT_MESA_TESTS=OFF -DFFLIGHT_FUZZ_REPLAYS=OFF \
    -DFFLIGHT_TEST_CODE_FLAGS="-O0;-g1" >/dev/null || return 1
  nice -n 10 cmake --build "$dir" -j "$(nproc)" "$@" || return 1
}

# Fails when the run left any sanitizer report. With
# allocator_may_return_null, ASan notes each allocation it refused ("WARNING:
# AddressSanitizer failed to allocate 0x... bytes": a test's job too big for
# memory, answered too_large); a log holding only such notes is no report.
check_logs() {  # DIR
  local logs="$1" reports="" f
  for f in $(find "$logs" -type f -size +0 | sort); do
    if grep -qvE '^==([^=]+==)?[0-9]+==WARNING: AddressSanitizer failed to allocate 0x[0-9a-f]+ bytes$' "$f"; then
      reports+="$f "
    else
      echo "sanitize: ${f#"$root"/}: $(wc -l <"$f") refused allocation(s), as the tests intend"
    fi
  done
  if [[ -n $reports ]]; then
    echo "sanitize: reports in $logs:" >&2
    for f in $reports; do
      echo "==== $f" >&2
      head -n 80 "$f" >&2
    done
    return 1
  fi
  echo "sanitize: no sanitizer reports in ${logs#"$root"/}"
}

# test_client's cases whose timing assertions code 5-15x slower cannot meet
# on a busy machine: an open loop held at 200 jobs/s; jobs done within 0.5 s
# of the start; a run of 20 jobs over in under 0.9 s, process start included;
# a latency below 500 ms without a stall; at most one failed job
# per connection when a server is killed and restarted (a reconnect that lands
# in the dying server's accept queue fails once more); a rate sweep whose first
# step must keep 20 jobs/s on an instrumented reference device, no job sent
# 50 ms late. They run in the plain build (scripts/test.sh); everything else
# runs here too.
timing_cases=('~fflight bench against a healthy server*' '~fflight bench gives up on a server*'
  '~open-loop latency grows by the time a server stalls' '~fflight bench reconnects past a server killed*'
  '~fflight bench ends with its last answer*' '~fflight bench --rate-sweep finds the knee*')

# test_opencl's cases of millions of vertices and of 8-bit colors over every
# channel value spend minutes in the instrumented CPU reference, not in the
# engine's host code (which every fflightd of the server tests runs here
# too); they run in the plain build.
opencl_long_cases=('~OpenCL on big meshes and many lights' '~OpenCL matches the reference on 8-bit colors*')

run_asan() {
  local dir="$root/build-asan" logs="$root/build-asan/sanitizer-logs"
  local start=$SECONDS
  configure_and_build "$dir" address,undefined "-O1 -g1" || return 1
  rm -rf "$logs" && mkdir -p "$logs"
  # allocator_may_return_null: a job too big for memory must throw bad_alloc
  # as it does without ASan (test_hostile_faults checks the too_large answer).
  # quarantine_size_mb: freed memory ASan holds back to catch use after free
  # (256 MiB by default) would count in the RSS bounds of test_hostile_input;
  # 32 MiB still covers the lifetime of a job's buffers.
  export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1:quarantine_size_mb=32:detect_stack_use_after_return=0:strict_string_checks=1:check_initialization_order=1:log_exe_name=1:log_path=$logs/asan"
  export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_exe_name=1:log_path=$logs/ubsan"
  local status=0
  (cd "$dir" && ctest -j "$(nproc)" --output-on-failure --timeout 1800 -E '^(test_client|test_opencl)$') || status=$?
  # The two left out above, beside each other as ctest -j2 would run them.
  export FFLIGHTD="$dir/server/fflightd" FFLIGHT="$dir/client/fflight" FFLIGHT_TEST_SOURCE_DIR="$root/tests"
  "$dir/tests/test_opencl" --use-colour no "${opencl_long_cases[@]}" >"$logs/../test_opencl.out" 2>&1 &
  local opencl_tests=$!
  # Its output kept too (build-asan/test_client.out): a failure is named there when the log is cut.
  "$dir/tests/test_client" --use-colour no "${timing_cases[@]}" 2>&1 | tee "$logs/../test_client.out" || status=$?
  wait "$opencl_tests" || status=$?
  cat "$logs/../test_opencl.out"
  unset FFLIGHTD FFLIGHT FFLIGHT_TEST_SOURCE_DIR
  unset ASAN_OPTIONS LSAN_OPTIONS UBSAN_OPTIONS
  check_logs "$logs" || status=1
  echo "sanitize: asan+ubsan took $((SECONDS - start))s"
  return "$status"
}

run_tsan() {
  local dir="$root/build-tsan" logs="$root/build-tsan/sanitizer-logs"
  local start=$SECONDS
  configure_and_build "$dir" thread "-O2 -g1" --target test_server test_tls test_hostile_tls fflightd fflight || return 1
  rm -rf "$logs" && mkdir -p "$logs"
  export TSAN_OPTIONS="halt_on_error=0:second_deadlock_stack=1:history_size=4:suppressions=$supp/tsan.supp:log_exe_name=1:log_path=$logs/tsan"
  local status=0
  # test_server only: its fflightd takes many connections, pipelined jobs,
  # batches, stats and a drain at once. fflight is single-threaded (one I/O
  # thread), so test_client under TSan would check the same server again, at
  # the cost of another 5 minutes of CI.
  export FFLIGHTD="$dir/server/fflightd" FFLIGHT="$dir/client/fflight" FFLIGHT_TEST_SOURCE_DIR="$root/tests"
  "$dir/tests/test_server" --use-colour no || status=$?
  # Over TLS: the handshake and its timeout timer race on one stream, a
  # SIGHUP swaps the context while other threads accept with it.
  local tls_start=$SECONDS
  "$dir/tests/test_tls" --use-colour no || status=$?
  "$dir/tests/test_hostile_tls" --use-colour no || status=$?
  echo "sanitize: tsan's TLS tests took $((SECONDS - tls_start))s"
  unset TSAN_OPTIONS FFLIGHTD FFLIGHT FFLIGHT_TEST_SOURCE_DIR
  check_logs "$logs" || status=1
  echo "sanitize: tsan took $((SECONDS - start))s"
  return "$status"
}

# Instrumented code is several times slower: fflightd's default 30 s to finish
# accepted jobs on SIGTERM (test_server's drain test lights 4 x 200,000
# vertices after the signal) becomes 300 s. Tests that name their own keep
# theirs.
export FFLIGHT_GRACE_PERIOD=300
# Likewise the 30 s for a client to take a response: the drain test reads its
# four 200,000-vertex answers one after another, and an instrumented client
# decodes each for longer than that while the server waits to write the next.
export FFLIGHT_WRITE_TIMEOUT=300
# And test_server's 60 s to send or receive one message (64 connections'
# pipelined jobs, answered by an instrumented server on 2 cores).
export FFLIGHT_TEST_IO_TIMEOUT=300

failed=0
for k in "${kinds[@]}"; do
  case "$k" in
    asan) run_asan || failed=1 ;;
    tsan) run_tsan || failed=1 ;;
    *) echo "usage: scripts/sanitize.sh [asan|tsan]..." >&2; exit 2 ;;
  esac
done
exit "$failed"
