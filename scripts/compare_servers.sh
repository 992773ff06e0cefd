#!/usr/bin/env bash
# Two fflightd builds side by side, interleaved (A, B, A, B, ...), with one
# fflight client: each round starts the server on 127.0.0.1, warms it, runs
# `fflight bench --requests JOBS` with the given options, and prints jobs/s,
# the latency's p50 and p99, and the server's CPU time per job (utime+stime
# of fflightd over the measured jobs).
#   scripts/compare_servers.sh A_FFLIGHTD B_FFLIGHTD [bench options...]
#   ROUNDS=3 JOBS=30000 scripts/compare_servers.sh old/fflightd build/server/fflightd \
#     --encoding binary --vertices 1k --lights 8 --concurrency 64
# FFLIGHT names the client (default build/client/fflight).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
(($# >= 2)) || { echo "usage: scripts/compare_servers.sh A_FFLIGHTD B_FFLIGHTD [bench options...]" >&2; exit 2; }
servers=("$1" "$2")
shift 2
client="${FFLIGHT:-$root/build/client/fflight}"
rounds="${ROUNDS:-3}" jobs="${JOBS:-30000}"
tick=$(getconf CLK_TCK)
for b in "${servers[@]}" "$client"; do [[ -x $b ]] || { echo "compare_servers: $b is not executable" >&2; exit 1; }; done

source "$root/scripts/fflightd_start.sh"
run() {  # LABEL FFLIGHTD
  local label=$1 bin=$2 report pid address="" before after
  shift 2
  report=$(mktemp)
  fflightd_start compare_servers /dev/null -- "$bin"
  pid=$started_pid address=$started_address
  fflightd_wait_ready compare_servers "$client" "$address" "$pid"
  "$client" bench --server "$address" --requests 3000 --warmup 0 "$@" >/dev/null || true
  before=$(awk '{print $14 + $15}' "/proc/$pid/stat")
  "$client" bench --server "$address" --json --requests "$jobs" --warmup 0 "$@" >"$report" || true
  after=$(awk '{print $14 + $15}' "/proc/$pid/stat")
  kill -TERM $pid
  wait $pid || true
  python3 - "$label" "$report" "$before" "$after" "$tick" "$jobs" <<'PY'
import json, sys
label, path, before, after, tick, jobs = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
r = json.load(open(path))
cpu_us = (after - before) / tick / jobs * 1e6
print(f"{label}: {r['jobs_per_s']:9.1f} jobs/s  p50 {r['latency_ms']['p50']:8.3f} ms  p99 {r['latency_ms']['p99']:8.3f} ms"
      f"  server CPU {cpu_us:7.1f} us/job  errors {sum(r['errors'].values())}")
PY
  rm -f "$report"
}

for round in $(seq "$rounds"); do
  run "A ${servers[0]}" "${servers[0]}" "$@"
  run "B ${servers[1]}" "${servers[1]}" "$@"
done
