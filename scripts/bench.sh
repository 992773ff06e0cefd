#!/usr/bin/env bash
# The benchmarks, one command: sets up and builds (scripts/setup.sh), runs
# build/bench/fflight_bench (machine limits, reference, kernel resident and
# with copies, engine.run; Google Benchmark JSON), then the daemon end to end
# over 127.0.0.1 with `fflight bench` (JSON and binary encodings), and
# the load-latency curve (open loop at 25, 50, 80, 90% of the small jobs'
# closed-loop capacity), the mixed load (small jobs alone and beside a stream
# of big jobs, the stream alone) and the goodput under twice the capacity,
# and formats it all into docs/PERFORMANCE.md,
# docs/performance.png and docs/latency-load.png (scripts/perf_report.py;
# gnuplot-nox is installed with apt-get if missing).
#
# Environment:
#   BENCH_DURATION=S     seconds measured per end-to-end run (default 5; plus 1 s warm-up)
#   BENCH_CURVE_DURATION=S  seconds at each load of the load-latency curve (default 20, quick 1)
#   BENCH_MIXED_DURATION=S  seconds of each mixed-load run and of the overload run (default 20, quick 2)
#   BENCH_TIMEOUT=S      how long a run waits at its end for answers still due (default 30, quick 5)
#   BENCH_QUICK=1        smoke test: 1k and 64k vertices only, 1 s runs; writes
#                        out/perf-quick/ (report included) and leaves docs/ alone
#   BENCH_FILTER=REGEX   Google Benchmark filter for fflight_bench (default: all)
#   BENCH_BUILD_DIR=DIR  binaries from DIR instead of build/ (with BENCH_SKIP_SETUP=1,
#                        an existing build, e.g. build-bench/)
#   BENCH_SKIP_SETUP=1   do not run scripts/setup.sh
#   BENCH_ONLY=LIST      only these sections, comma-separated: kernels, e2e, small,
#                        curve, mixed, scenes, tls, targets (curve and mixed run small too, for the
#                        capacity; targets: issue 19's ratios, i.e. fflight_bench's 8-light rows
#                        they need (kernel on the benchmark scene and the coherent meshes, the
#                        scalar loop, Mesa) and the end-to-end JSON and binary runs at 1M x 8,
#                        each unless kernels or e2e runs anyway); writes out/perf-only/
#                        (report included) and leaves docs/ alone
#   BENCH_OUT=DIR        where the JSON reports go (default out/perf, quick: out/perf-quick)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
quick=${BENCH_QUICK:-0}
build=${BENCH_BUILD_DIR:-$root/build}
[[ $build = /* ]] || build="$root/$build"
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)

only=${BENCH_ONLY:-}
# Whether section $1 runs.
want() { [[ -z $only || ",$only," == *",$1,"* ]]; }
if want curve || want mixed; then [[ -z $only ]] || only+=",small"; fi

if [[ $quick == 1 ]]; then
  out=${BENCH_OUT:-$root/out/perf-quick}
  doc="$out/PERFORMANCE.md"
  png="$out/performance.png"
  duration=${BENCH_DURATION:-1}
  warmup=0.3
  timeout=${BENCH_TIMEOUT:-5}
  sizes=(1024 65536)
  curve_duration=${BENCH_CURVE_DURATION:-1}
  mixed_duration=${BENCH_MIXED_DURATION:-2}
  big_vertices=262144
  gbench_args=(--benchmark_filter="${BENCH_FILTER:-/(1024|65536)/(1|8)/}" --benchmark_min_time=0.05
               --probe_seconds=0.2)
else
  out=${BENCH_OUT:-$root/out/perf}
  doc="$root/docs/PERFORMANCE.md"
  png="$root/docs/performance.png"
  duration=${BENCH_DURATION:-5}
  warmup=1
  timeout=${BENCH_TIMEOUT:-30}
  sizes=(1024 65536 1048576 4194304)
  curve_duration=${BENCH_CURVE_DURATION:-20}
  mixed_duration=${BENCH_MIXED_DURATION:-20}
  big_vertices=4194304
  gbench_args=()
  [[ -z ${BENCH_FILTER:-} ]] || gbench_args+=(--benchmark_filter="$BENCH_FILTER")
fi
if [[ -n $only ]]; then
  out=${BENCH_OUT:-$root/out/perf-only}
  doc="$out/PERFORMANCE.md"
  png="$out/performance.png"
fi

[[ ${BENCH_SKIP_SETUP:-0} == 1 ]] || "$root/scripts/setup.sh"
if ! command -v gnuplot >/dev/null 2>&1; then
  echo "bench: installing gnuplot-nox (for the plot)" >&2
  { "${sudo_cmd[@]}" apt-get update -qq &&
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends gnuplot-nox >&2; } ||
    echo "bench: could not install gnuplot-nox; the report will have no plot" >&2
fi

bench_bin="$build/bench/fflight_bench"
server_bin="$build/server/fflightd"
client_bin="$build/client/fflight"
for b in "$bench_bin" "$server_bin" "$client_bin"; do
  [[ -x $b ]] || { echo "bench: $b is missing (build it, or run without BENCH_SKIP_SETUP)" >&2; exit 1; }
done

mkdir -p "$out"
rm -f "$out"/*.json "$out"/*.server "$out/commands.txt" "$out/cpu.txt"
# Every command that produces a figure, as run, for the report.
record() {
  local line="" a
  for a in "$@"; do
    a=${a//"$root"\//}
    [[ $a =~ ^[A-Za-z0-9_./:=,+@%-]+$ ]] || a="'${a//\'/\'\\\'\'}'"
    line+="${line:+ }$a"
  done
  echo "$line" >>"$out/commands.txt"
}

# ---- 1. fflight_bench: machine limits, reference, kernel, engine.run --------
if want kernels; then
  cmd=("$bench_bin" --benchmark_out="$out/kernels.json" --benchmark_out_format=json "${gbench_args[@]}")
  record "${cmd[@]}"
  echo "bench: ${cmd[*]}" >&2
  "${cmd[@]}"
fi
# Issue 19's targets without the whole kernels section: only the rows its
# ratios need (8 lights; the kernel alone on the benchmark scene and on the
# coherent meshes, engine.run on both, the scalar loop, Mesa).
if want targets && ! want kernels; then
  cmd=("$bench_bin" --benchmark_out="$out/targets.json" --benchmark_out_format=json
       --benchmark_filter='^BM_((kernel_resident|engine_run)/(65536|1048576)|(kernel_coherent|kernel_demo|engine_run_coherent|scalar|mesa|mesa_immediate)/[0-9]+)/8/')
  # Ratios of rows run minutes apart on a shared machine swing by 20-40%:
  # three repetitions of each, interleaved at random, and their medians.
  if [[ $quick == 1 ]]; then
    cmd+=(--benchmark_min_time=0.05 --probe_seconds=0.2)
  else
    cmd+=(--benchmark_repetitions=3 --benchmark_enable_random_interleaving=true)
  fi
  record "${cmd[@]}"
  echo "bench: ${cmd[*]}" >&2
  "${cmd[@]}"
fi
# Which CPU the figures are from (for the report).
if want kernels || want targets; then
  grep -m1 '^model name' /proc/cpuinfo 2>/dev/null | sed 's/^[^:]*: *//' >"$out/cpu.txt" || true
fi

# ---- 2. end to end: fflightd on 127.0.0.1, `fflight bench` ------------------
# start_server LOG ARGS...: an fflightd on 127.0.0.1 (port 0), recorded; sets
# started_pid and started_address (scripts/fflightd_start.sh).
source "$root/scripts/fflightd_start.sh"
started_pids=()
trap 'for p in "${started_pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done' EXIT
start_server() {
  local log=$1
  shift
  record "$server_bin" --listen 127.0.0.1:0 "$@"
  fflightd_start bench "$log" -- "$server_bin" "$@"
  started_pids+=("$started_pid")
}
wait_ready() { fflightd_wait_ready bench "$client_bin" "$@"; }
log="$out/fflightd.log"
start_server "$log"
server=$started_pid
address=$started_address
wait_ready "$address" "$server"
echo "bench: fflightd is listening on $address" >&2

# The server's CPU time so far, in seconds (utime + stime from /proc).
server_cpu_s() { awk -v hz="$(getconf CLK_TCK)" '{ print ($14 + $15) / hz }' "/proc/$server/stat"; }

# e2e NAME ENCODING VERTICES LIGHTS CONCURRENCY [RATE]: one `fflight bench`
# run, closed loop (CONCURRENCY connections, a job in flight on each) or, with
# RATE, open loop (RATE jobs/s over CONCURRENCY connections, latency from each
# job's due time); its JSON report in $out/NAME.json (kept when the run had
# errors: they are in it).
e2e() {
  local name=$1 encoding=$2 vertices=$3 lights=$4 concurrency=$5 rate=${6:-} status=0
  # 4M-vertex jobs: a longer warm-up, for the server's first touch of the
  # memory they need (slow here; it is kept and reused afterwards).
  local warm=$warmup
  if ((vertices >= 4194304)) && [[ $quick != 1 ]]; then warm=8; fi
  local load=(--concurrency "$concurrency") duration=${run_duration:-$duration}
  [[ -z $rate ]] || load=(--connections "$concurrency" --rate "$rate")
  local cmd=("$client_bin" bench --server "$address" --json "${load[@]}" --duration "$duration"
             --warmup "$warm" --timeout "$timeout" --vertices "$vertices" --lights "$lights" --encoding "$encoding"
             "${e2e_extra[@]}")
  record "${cmd[@]/#$address/127.0.0.1:PORT}"
  echo "bench: end to end, $encoding, $vertices vertices x $lights lights, ${rate:+$rate jobs/s over }$concurrency connections, ${duration} s" >&2
  local cpu_before wall_before
  cpu_before=$(server_cpu_s)
  wall_before=${EPOCHREALTIME/,/.}
  "${cmd[@]}" >"$out/$name.json" || status=$?
  # The server's CPU over the whole run (warm-up and drain included), beside the
  # report's client_cpu_cores: which of the two the 2 cores went to.
  python3 -c 'import json, sys, time; json.dump({"server_cpu_cores": (float(sys.argv[2]) - float(sys.argv[1])) / (time.time() - float(sys.argv[3]))}, open(sys.argv[4], "w"))' \
    "$cpu_before" "$(server_cpu_s)" "$wall_before" "$out/$name.server"
  if ((status != 0)); then
    echo "bench: fflight bench exited with $status (errors are counted in $out/$name.json)" >&2
    [[ -s $out/$name.json ]] || rm -f "$out/$name.json"
  fi
}
e2e_extra=()  # more `fflight bench` arguments for the next e2e runs
concurrency_for() { if (($1 <= 1024)); then echo 64; else echo 2; fi; }

if want e2e; then
  for encoding in json binary; do
    for v in "${sizes[@]}"; do
      e2e "e2e_${encoding}_${v}x8" "$encoding" "$v" 8 "$(concurrency_for "$v")"
    done
    if [[ $quick != 1 ]]; then
      for l in 1 64; do e2e "e2e_${encoding}_1048576x${l}" "$encoding" 1048576 "$l" 2; done
    fi
  done
fi
# Issue 19's end-to-end ratios: JSON and binary 1M x 8 (the e2e section's own
# runs when it runs).
if want targets && ! want e2e; then
  target_vertices=1048576
  [[ $quick == 1 ]] && target_vertices=65536
  for encoding in json binary; do
    e2e "e2e_${encoding}_${target_vertices}x8" "$encoding" "$target_vertices" 8 "$(concurrency_for "$target_vertices")"
  done
fi
# The small-jobs target: 1k vertices x 8 lights, 64 connections, binary; the
# capacity (closed loop), then the latency at the target's 10,000 jobs/s
# (open loop, as wrk2 measures it).
if want small; then
  e2e small_binary_1024x8_c64 binary 1024 8 64
  e2e small_binary_1024x8_c64_r10000 binary 1024 8 64 10000
fi
# The load-latency curve: the same small jobs in an open loop at 25, 50, 80 and
# 90% of the closed loop's capacity just measured (latency from each job's due
# time, so a backlog shows), each held for BENCH_CURVE_DURATION seconds.
capacity=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["jobs_per_s"])' \
             "$out/small_binary_1024x8_c64.json" 2>/dev/null || echo 0)
if ! want curve; then
  :
elif python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) > 0 else 1)' "$capacity"; then
  saved_duration=$duration
  duration=$curve_duration
  for pct in 25 50 80 90; do
    rate=$(python3 -c 'import sys; print(max(1, round(float(sys.argv[1]) * int(sys.argv[2]) / 100)))' "$capacity" "$pct")
    e2e "curve_binary_1024x8_p$pct" binary 1024 8 64 "$rate"
  done
  duration=$saved_duration
else
  echo "bench: no closed-loop capacity for the small jobs: no load-latency curve" >&2
fi

# The mixed load (the scheduling issue): small jobs (1k x 8, open loop at
# 2,000 jobs/s or 40% of their capacity, whichever is less, 16 connections)
# alone; a stream of big jobs (4M x 8, one connection, closed loop) alone;
# then both at once, the stream started first and still running when the
# small jobs' run ends. Then the goodput (jobs answered ok per second) of an
# open loop offered twice the small jobs' closed-loop capacity.
if ! want mixed; then
  :
elif python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) > 0 else 1)' "$capacity"; then
  small_rate=$(python3 -c 'import sys; print(max(1, round(min(2000, 0.4 * float(sys.argv[1])))))' "$capacity")
  run_duration=$mixed_duration
  e2e mixed_small_alone binary 1024 8 16 "$small_rate"
  e2e mixed_big_alone binary "$big_vertices" 8 1
  # The stream's warm-up (8 s at 4M, e2e's), then the small jobs' warm-up and
  # run inside the stream's measured time.
  big_warm=$warmup
  if ((big_vertices >= 4194304)) && [[ $quick != 1 ]]; then big_warm=8; fi
  run_duration=$(python3 -c 'import sys; print(float(sys.argv[1]) + float(sys.argv[2]) + 1)' "$mixed_duration" "$warmup")
  e2e mixed_big_beside binary "$big_vertices" 8 1 &
  big_stream=$!
  sleep "$big_warm"
  run_duration=$mixed_duration
  e2e mixed_small_beside binary 1024 8 16 "$small_rate"
  wait $big_stream || true
  overload_rate=$(python3 -c 'import sys; print(max(1, round(2 * float(sys.argv[1]))))' "$capacity")
  e2e overload_binary_1024x8_2x binary 1024 8 64 "$overload_rate"
  unset run_duration
else
  echo "bench: no closed-loop capacity for the small jobs: no mixed load, no overload run" >&2
fi

# Scenes (the scenes issue): one mesh of ~1M vertices x 8 lights as one
# object, then cut into 10, 100 and 1,000 objects (own modelviews and
# materials), beside the same mesh sent as a plain job, end to end.
if want scenes && "$client_bin" bench --help 2>&1 | grep -q -- '--objects'; then
  scene_vertices=1048576
  [[ $quick == 1 ]] && scene_vertices=65536
  e2e "scenes_binary_${scene_vertices}x8_mesh" binary "$scene_vertices" 8 2
  for n in 1 10 100 1000; do
    e2e_extra=(--objects "$n")
    e2e "scenes_binary_${scene_vertices}x8_o$n" binary "$scene_vertices" 8 2
  done
  e2e_extra=()
elif want scenes; then
  echo "bench: this fflight has no --objects: no scenes section" >&2
fi

# TLS (the TLS issue): a second fflightd with the test certificates
# (scripts/make_test_certs.sh), and the same runs on both, one after the
# other: binary 1M x 8 over 2 connections, small jobs 1k x 8 over 64.
if want tls && "$server_bin" --help 2>&1 | grep -q -- '--tls-cert' && command -v openssl >/dev/null 2>&1; then
  certs=$(mktemp -d)
  "$root/scripts/make_test_certs.sh" "$certs" >/dev/null
  start_server "$out/fflightd-tls.log" --tls-cert "$certs/server.pem" --tls-key "$certs/server.key"
  tls_server=$started_pid
  tls_address=$started_address
  tls_args=(--tls-ca "$certs/ca.pem")
  wait_ready "$tls_address" "$tls_server" "${tls_args[@]}"
  plain_server=$server plain_address=$address
  big=1048576
  [[ $quick == 1 ]] && big=65536
  for run in "binary $big 8 2" "binary 1024 8 64"; do
    read -r enc v l c <<<"$run"
    server=$plain_server address=$plain_address e2e_extra=()
    e2e "tls_plain_${enc}_${v}x${l}" "$enc" "$v" "$l" "$c"
    server=$tls_server address=$tls_address e2e_extra=("${tls_args[@]}")
    e2e "tls_tls_${enc}_${v}x${l}" "$enc" "$v" "$l" "$c"
  done
  server=$plain_server address=$plain_address e2e_extra=()
  kill -TERM "$tls_server"
  wait "$tls_server" || echo "bench: the TLS fflightd exited with $?" >&2
  rm -rf "$certs"
elif want tls; then
  echo "bench: no TLS in this fflightd (or no openssl): no TLS section" >&2
fi

kill -TERM $server
wait $server || echo "bench: fflightd exited with $? (its log: $log)" >&2
trap - EXIT
echo "bench: fflightd stopped; its log is in ${log#"$root"/}" >&2

# ---- 3. the report ------------------------------------------------------------
mode=full
[[ -n $only ]] && mode=partial
[[ $quick == 1 ]] && mode=quick
[[ -f $doc ]] || cp "$root/docs/PERFORMANCE.md" "$doc"
python3 "$root/scripts/perf_report.py" --perf "$out" --doc "$doc" --png "$png" --mode "$mode"
