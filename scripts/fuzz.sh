#!/usr/bin/env bash
# Fuzzes the request decoders and validation (tests/fuzz/) with libFuzzer.
#
#   scripts/fuzz.sh [SECONDS]     each target for SECONDS (default 60)
#
# Installs clang and its runtimes when missing, builds the targets with
# -fsanitize=fuzzer,address,undefined into build-fuzz/, and runs each one on
# a scratch corpus (build-fuzz/corpus/<target>/, kept between runs: new
# inputs go there, never into the checked-in tests/fuzz/corpus/), reading the
# checked-in corpus and past crash inputs (tests/fuzz/crashes/<target>/)
# too. Prints each target's executions and coverage (libFuzzer's cov: edges
# and ft: features) and exits non-zero if any target crashed, leaked, timed
# out or broke an invariant; the input that did is kept in
# build-fuzz/artifacts/<target>/.
#
# Environment: FUZZ_TARGETS (default: all three), FUZZ_JOBS (targets run at
# once, default 1), FUZZ_NICE (niceness, default 19: the machine may be
# measuring something else), FUZZ_ARGS (more libFuzzer flags).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-60}"
[[ $seconds =~ ^[0-9]+$ && $seconds -gt 0 ]] || { echo "usage: scripts/fuzz.sh [SECONDS]" >&2; exit 2; }
read -r -a targets <<<"${FUZZ_TARGETS:-fuzz_json_request fuzz_binary_request fuzz_validate}"
jobs="${FUZZ_JOBS:-1}"
niceness="${FUZZ_NICE:-19}"
build="$root/build-fuzz"

# clang 14 (Debian 12) with libFuzzer and the sanitizer runtimes.
"$root/scripts/apt_install.sh" --with-project-packages clang libclang-rt-14-dev
for lib in libclang_rt.fuzzer-x86_64.a libclang_rt.asan-x86_64.a libclang_rt.ubsan_standalone-x86_64.a; do
  if [[ -z $(find /usr/lib/llvm-*/lib/clang -name "$lib" 2>/dev/null) ]]; then
    echo "fuzz: clang's $lib is missing (package libclang-rt-14-dev)" >&2
    exit 1
  fi
done

# -g1 (line tables) for RelWithDebInfo's -g: the reports keep their lines.
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DFFLIGHT_FUZZ=ON -DFFLIGHT_BUILD_BENCH=OFF -DFFLIGHT_MESA_TESTS=OFF >/dev/null
nice -n 10 cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"

# Reports go to stderr and the log; leaks are errors; UB aborts (the build
# makes it fatal too).
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:symbolize=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"

run_target() {
  local t="$1" corpus="$build/corpus/$1" artifacts="$build/artifacts/$1" log="$build/logs/$1.log"
  mkdir -p "$corpus" "$artifacts" "$build/logs"
  # -timeout is wall-clock time: at nice 19 on a busy machine an input of a
  # few milliseconds has been starved for 14 s, so the bound is 60 s, which
  # still catches a hang or an input thousands of times slower than the rest.
  local args=(-max_total_time="$seconds" -print_final_stats=1 -timeout=60 -rss_limit_mb=2048
              -artifact_prefix="$artifacts/")
  case "$t" in
    fuzz_json_request | fuzz_binary_request) args+=(-dict="$root/tests/fuzz/json.dict" -max_len=16384) ;;
    *) args+=(-max_len=4096) ;;
  esac
  local dirs=("$corpus" "$root/tests/fuzz/corpus/$t")
  [[ -d $root/tests/fuzz/crashes/$t ]] && dirs+=("$root/tests/fuzz/crashes/$t")
  local status=0
  # shellcheck disable=SC2086
  nice -n "$niceness" "$build/tests/fuzz/$t" "${args[@]}" ${FUZZ_ARGS:-} "${dirs[@]}" >"$log" 2>&1 || status=$?
  echo "$status" >"$build/logs/$t.status"
}

echo "fuzz: ${targets[*]} for ${seconds}s each, $jobs at a time (nice $niceness)"
start=$(date +%s)
running=0
for t in "${targets[@]}"; do
  run_target "$t" &
  running=$((running + 1))
  if ((running >= jobs)); then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true

failed=0
printf '\n%-22s %8s %12s %9s %7s %8s %8s %s\n' target seconds executions exec/s cov ft corpus result
for t in "${targets[@]}"; do
  log="$build/logs/$t.log"
  status=$(cat "$build/logs/$t.status" 2>/dev/null || echo 1)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\)\/.*/\1/p' <<<"$last")
  result=ok
  if [[ $status != 0 ]] || grep -qE '^==[0-9]+== ?ERROR|^SUMMARY: |runtime error:|fuzz invariant broken|deadly signal' "$log"; then
    result="FAILED (exit $status)"
    failed=1
  fi
  printf '%-22s %8s %12s %9s %7s %8s %8s %s\n' "$t" "$seconds" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" \
    "${corp:-?}" "$result"
done
echo "fuzz: $(( $(date +%s) - start ))s in all; logs in build-fuzz/logs/"

if ((failed)); then
  for t in "${targets[@]}"; do
    log="$build/logs/$t.log"
    if grep -qE '^==[0-9]+== ?ERROR|^SUMMARY: |runtime error:|fuzz invariant broken|deadly signal' "$log" ||
       [[ $(cat "$build/logs/$t.status" 2>/dev/null || echo 1) != 0 ]]; then
      echo
      echo "==== $t: the end of its log ($log)"
      tail -n 60 "$log"
      echo "==== inputs it left in build-fuzz/artifacts/$t/:"
      ls -l "$build/artifacts/$t/" || true
      echo "Reproduce: build-fuzz/tests/fuzz/$t build-fuzz/artifacts/$t/<file>; once fixed, copy the file"
      echo "into tests/fuzz/crashes/$t/ (the test_$t ctest replays it) and add a test for the bug."
    fi
  done
  exit 1
fi
