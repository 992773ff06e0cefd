#!/usr/bin/env bash
# The main job, end to end: sets everything up, starts fflightd on a free
# port of 127.0.0.1, lights the built-in demo mesh through it with the
# client, writes out/demo.ply and out/demo.png, prints a summary, stops the
# server.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/setup.sh"
mkdir -p "$root/out"
log="$root/out/fflightd.log"
out=$(mktemp)
"$root/build/server/fflightd" --listen 127.0.0.1:0 >"$out" 2>"$log" &
server=$!
trap 'kill $server 2>/dev/null || true; rm -f "$out"' EXIT
for _ in $(seq 300); do
  grep -q "listening on" "$out" && break
  kill -0 $server 2>/dev/null || { cat "$log" >&2; exit 1; }
  sleep 0.1
done
address=$(sed -n 's/^listening on //p' "$out")
echo "fflightd is listening on $address"
"$root/build/client/fflight" light --server "$address" -o "$root/out/demo.ply" --png "$root/out/demo.png"
"$root/build/client/fflight" verify --server "$address" --jobs 4 --quiet
kill -TERM $server
wait $server
echo "fflightd stopped cleanly; its log is in out/fflightd.log"
