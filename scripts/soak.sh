#!/usr/bin/env bash
# Soak test (not in CI): fflightd under a steady open-loop load at about 80%
# of its measured capacity for MINUTES (default 10), its RSS sampled from
# /proc every 10 s. Fails (exit 1) when any job gets an error or goes
# unanswered, or when the RSS does not stay flat.
#
#   scripts/soak.sh [MINUTES]
#
# Steps: scripts/setup.sh (install and build, idempotent); fflightd on a free
# port of 127.0.0.1; capacity from a short closed-loop `fflight bench`
# (SOAK_VERTICES x SOAK_LIGHTS, SOAK_CONCURRENCY connections); then
# `fflight bench --rate <SOAK_FRACTION of it> --duration <MINUTES*60>`;
# then SIGTERM (the server must exit 0). Prints the errors, the latency
# percentiles and the RSS series; writes everything to SOAK_OUT.
#
# Flatness: after the warm-up (the first SOAK_WARMUP_S seconds of load), the
# largest RSS of the second half of the samples is within SOAK_FLAT_PCT
# percent (and SOAK_FLAT_SLACK_MIB) of the largest of the first half.
#
# Environment:
#   SOAK_VERTICES=1000 SOAK_LIGHTS=8   the job (the benchmark scene)
#   SOAK_CONCURRENCY=32                closed-loop connections for the capacity,
#                                      and open-loop connections for the soak
#   SOAK_CAPACITY_S=20                 seconds measured for the capacity
#   SOAK_FRACTION=0.8                  of the capacity
#   SOAK_BASELINE_S=20                 seconds of the baseline: open loop at 25% of the capacity
#   SOAK_P99_RATIO=10                  the soak fails when its p99 is above this many times
#                                      the baseline's p50 (the tail-latency issue's bound)
#   SOAK_ENCODING=binary               or json
#   SOAK_SAMPLE_S=10                   RSS sampling period
#   SOAK_WARMUP_S=60                   samples ignored by the flatness check
#   SOAK_FLAT_PCT=10 SOAK_FLAT_SLACK_MIB=4
#   SOAK_BUILD_DIR=DIR                 binaries from DIR (default build/)
#   SOAK_SKIP_SETUP=1                  do not run scripts/setup.sh
#   SOAK_OUT=DIR                       reports (default out/soak)
#   SOAK_NICE=10                       niceness of server and client (shared machines)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
minutes=${1:-10}
[[ $minutes =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "usage: scripts/soak.sh [MINUTES]" >&2; exit 2; }
vertices=${SOAK_VERTICES:-1000}
lights=${SOAK_LIGHTS:-8}
concurrency=${SOAK_CONCURRENCY:-32}
capacity_s=${SOAK_CAPACITY_S:-20}
baseline_s=${SOAK_BASELINE_S:-20}
p99_ratio=${SOAK_P99_RATIO:-10}
fraction=${SOAK_FRACTION:-0.8}
encoding=${SOAK_ENCODING:-binary}
sample_s=${SOAK_SAMPLE_S:-10}
warmup_s=${SOAK_WARMUP_S:-60}
flat_pct=${SOAK_FLAT_PCT:-10}
flat_slack=${SOAK_FLAT_SLACK_MIB:-4}
niceness=${SOAK_NICE:-10}
build=${SOAK_BUILD_DIR:-$root/build}
[[ $build = /* ]] || build="$root/$build"
out=${SOAK_OUT:-$root/out/soak}
[[ $out = /* ]] || out="$root/$out"
command -v python3 >/dev/null || { echo "soak: python3 is needed to read the reports" >&2; exit 1; }

[[ ${SOAK_SKIP_SETUP:-0} == 1 ]] || "$root/scripts/setup.sh"
server_bin="$build/server/fflightd"
client_bin="$build/client/fflight"
for b in "$server_bin" "$client_bin"; do
  [[ -x $b ]] || { echo "soak: $b is missing (build it, or run without SOAK_SKIP_SETUP)" >&2; exit 1; }
done
mkdir -p "$out"
rm -f "$out/capacity.json" "$out/baseline.json" "$out/soak.json" "$out/rss.csv" "$out/summary.json"

# ---- the server ---------------------------------------------------------------
log="$out/fflightd.log"
source "$root/scripts/fflightd_start.sh"
fflightd_start soak "$log" --prefix nice -n "$niceness" -- "$server_bin"
server=$started_pid
address=$started_address
sampler=""
cleanup() {
  [[ -z $sampler ]] || kill "$sampler" 2>/dev/null || true
  kill -TERM "$server" 2>/dev/null || true
}
trap cleanup EXIT
"$client_bin" health --server "$address" >/dev/null || { echo "soak: fflightd at $address is not healthy" >&2; exit 1; }
echo "soak: fflightd (pid $server) on $address" >&2

bench() { nice -n "$niceness" "$client_bin" bench --server "$address" --json --vertices "$vertices" --lights "$lights" \
            --encoding "$encoding" "$@"; }

# ---- capacity ---------------------------------------------------------------------
echo "soak: capacity: closed loop, $concurrency connections, $vertices vertices x $lights lights, ${capacity_s} s" >&2
bench --concurrency "$concurrency" --duration "$capacity_s" --warmup 2 >"$out/capacity.json" ||
  { echo "soak: the capacity run failed (see $out/capacity.json)" >&2; exit 1; }
capacity=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["jobs_per_s"])' "$out/capacity.json")
rate=$(python3 -c 'import sys; print(max(1, round(float(sys.argv[1]) * float(sys.argv[2]))))' "$capacity" "$fraction")
seconds=$(python3 -c 'import sys; print(round(float(sys.argv[1]) * 60))' "$minutes")
echo "soak: capacity $(printf '%.0f' "$capacity") jobs/s; soaking at $rate jobs/s for $seconds s" >&2

# ---- the baseline: the latency at a light load ---------------------------------------
baseline_rate=$(python3 -c 'import sys; print(max(1, round(float(sys.argv[1]) * 0.25)))' "$capacity")
echo "soak: baseline: open loop at 25% of the capacity, $baseline_rate jobs/s, ${baseline_s} s" >&2
bench --rate "$baseline_rate" --connections "$concurrency" --duration "$baseline_s" --warmup 2 >"$out/baseline.json" ||
  { echo "soak: the baseline run failed (see $out/baseline.json)" >&2; exit 1; }

# ---- the soak, with the RSS sampled -----------------------------------------------
sample() {
  local start=$1 k=0
  echo "seconds,rss_kib,hwm_kib,threads,fds" >"$out/rss.csv"
  while kill -0 "$server" 2>/dev/null; do
    local now rss hwm threads fds
    now=${EPOCHREALTIME/,/.}
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$server/status" 2>/dev/null || true)
    hwm=$(awk '/^VmHWM:/ {print $2}' "/proc/$server/status" 2>/dev/null || true)
    threads=$(awk '/^Threads:/ {print $2}' "/proc/$server/status" 2>/dev/null || true)
    fds=$(find "/proc/$server/fd" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l)
    [[ -n $rss ]] || break
    python3 -c 'import sys; print(f"{float(sys.argv[1]) - float(sys.argv[2]):.1f},{sys.argv[3]},{sys.argv[4]},{sys.argv[5]},{sys.argv[6]}")' \
      "$now" "$start" "$rss" "$hwm" "$threads" "$fds" >>"$out/rss.csv"
    # Every sample_s from the start, however long a sample took.
    k=$((k + 1))
    sleep "$(python3 -c 'import sys, time; print(max(0.0, float(sys.argv[1]) + int(sys.argv[2]) * float(sys.argv[3]) - time.time()))' \
               "$start" "$k" "$sample_s")"
  done
}
sample "${EPOCHREALTIME/,/.}" &
sampler=$!
status=0
bench --rate "$rate" --connections "$concurrency" --duration "$seconds" --warmup 5 --timeout 30 >"$out/soak.json" || status=$?
kill "$sampler" 2>/dev/null || true
wait "$sampler" 2>/dev/null || true
sampler=""

kill -TERM "$server"
server_status=0
wait "$server" || server_status=$?
trap - EXIT

# ---- the report ---------------------------------------------------------------------
python3 - "$out" "$capacity" "$rate" "$status" "$server_status" "$warmup_s" "$flat_pct" "$flat_slack" \
  "$vertices" "$lights" "$concurrency" "$encoding" "$p99_ratio" <<'EOF'
import csv, json, os, sys
out, capacity, rate, status, server_status = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
warmup_s, flat_pct, flat_slack = float(sys.argv[6]), float(sys.argv[7]), float(sys.argv[8])
vertices, lights, concurrency, encoding = int(sys.argv[9]), int(sys.argv[10]), int(sys.argv[11]), sys.argv[12]
p99_ratio = float(sys.argv[13])
failures = []
baseline = json.load(open(os.path.join(out, "baseline.json")))
base_p50 = float(baseline["latency_ms"]["p50"])
try:
    soak = json.load(open(os.path.join(out, "soak.json")))
except (OSError, ValueError) as e:
    soak = None
    failures.append(f"no report from fflight bench ({e})")
rows = [dict(r) for r in csv.DictReader(open(os.path.join(out, "rss.csv")))]
samples = [(float(r["seconds"]), int(r["rss_kib"]) / 1024, int(r["hwm_kib"]) / 1024, int(r["threads"]), int(r["fds"])) for r in rows]

print(f"soak: {vertices} vertices x {lights} lights, {encoding}, {concurrency} connections")
print(f"  capacity (closed loop): {capacity:.0f} jobs/s; soak rate (open loop): {rate} jobs/s")
errors = 0
kept_up = None
if soak:
    errors = sum(soak["errors"].values())
    lat = soak["latency_ms"]
    print(f"  {soak['seconds']:.0f} s measured: {soak['jobs']} jobs answered, {soak['jobs_per_s']:.0f} jobs/s, errors: {errors}"
          + (" (" + ", ".join(f"{k} {v}" for k, v in soak["errors"].items()) + ")" if errors else ""))
    print("  latency ms (from each job's due time): " + "  ".join(f"{k} {lat[k]:.3f}" for k in ("p50", "p90", "p99", "p999", "max")))
    # Open loop: a server that keeps up answers about `rate` jobs a second
    # and its latency stays near the service time; one that falls behind
    # (a busier machine than at the capacity run) shows a growing backlog.
    kept_up = soak["jobs_per_s"] >= 0.95 * rate and lat["p99"] < 1000
    print(f"  {'kept up with' if kept_up else 'FELL BEHIND'} the offered rate: {soak['jobs_per_s']:.0f} of {rate} jobs/s"
          + ("" if kept_up else " (not counted as a failure: the machine had less to give than during the capacity"
                                 " run; rerun with a lower SOAK_FRACTION or on a quieter machine)"))
    bound = p99_ratio * base_p50
    print(f"  p99 {lat['p99']:.3f} ms = {lat['p99'] / base_p50 if base_p50 > 0 else float('inf'):.1f}x the p50 at 25% of"
          f" capacity ({base_p50:.3f} ms at {baseline['rate']:.0f} jobs/s): {'within' if lat['p99'] <= bound else 'ABOVE'}"
          f" the bound of {p99_ratio:g}x ({bound:.3f} ms)")
    if lat["p99"] > bound:
        failures.append(f"p99 {lat['p99']:.1f} ms above {p99_ratio:g}x the baseline's p50 ({bound:.2f} ms)")
    if errors:
        failures.append(f"{errors} errors")
    if soak["jobs"] == 0:
        failures.append("no job was answered")
if status != 0:
    failures.append(f"fflight bench exited with {status}")
if server_status != 0:
    failures.append(f"fflightd exited with {server_status} on SIGTERM")

print("  RSS over time (s: MiB, threads, fds):")
print("    " + "  ".join(f"{t:.0f}: {rss:.1f}" for t, rss, _, _, _ in samples))
steady = [s for s in samples if s[0] >= warmup_s]
flat = None
if len(steady) >= 4:
    half = len(steady) // 2
    first, second = max(s[1] for s in steady[:half]), max(s[1] for s in steady[half:])
    limit = max(first * (1 + flat_pct / 100), first + flat_slack)
    flat = second <= limit
    print(f"  after {warmup_s:.0f} s of warm-up: largest RSS {first:.1f} MiB in the first half, {second:.1f} MiB in the second"
          f" (limit {limit:.1f}): {'flat' if flat else 'GROWING'}")
    print(f"  threads {min(s[3] for s in steady)}-{max(s[3] for s in steady)}, fds {min(s[4] for s in steady)}-{max(s[4] for s in steady)},"
          f" peak RSS (VmHWM) {max(s[2] for s in samples):.1f} MiB")
    if not flat:
        failures.append("the RSS grew")
else:
    failures.append(f"only {len(steady)} RSS samples after the warm-up: run longer")

summary = {"capacity_jobs_per_s": capacity, "rate_jobs_per_s": rate, "baseline_p50_ms": base_p50,
           "p99_bound_ms": p99_ratio * base_p50, "errors": errors, "kept_up": kept_up,
           "latency_ms": soak["latency_ms"] if soak else None, "jobs": soak["jobs"] if soak else 0,
           "seconds": soak["seconds"] if soak else 0, "rss": [{"s": t, "rss_mib": r, "hwm_mib": h, "threads": th, "fds": f}
                                                             for t, r, h, th, f in samples],
           "flat": flat, "server_exit": server_status, "failures": failures}
json.dump(summary, open(os.path.join(out, "summary.json"), "w"), indent=2)
print("soak: " + ("PASS" if not failures else "FAIL: " + "; ".join(failures)))
sys.exit(1 if failures else 0)
EOF
