#!/bin/bash
# Writes HAProxy's configuration, /etc/haproxy/fflight.cfg with one server
# line per port of FFLIGHT_BACKENDS (HOST:FIRST-LAST), and runs HAProxy in
# the foreground. `show stat` and `show servers state` on its stats socket,
# /run/haproxy/admin.sock, tell which replicas are up.
set -euo pipefail

backends=${FFLIGHT_BACKENDS:-127.0.0.1:7801-7816}
if [[ ! $backends =~ ^(.+):([0-9]+)(-([0-9]+))?$ ]]; then
  echo "haproxy-entrypoint: FFLIGHT_BACKENDS: expected HOST:FIRST-LAST, got '$backends'" >&2
  exit 2
fi
host=${BASH_REMATCH[1]} first=${BASH_REMATCH[2]} last=${BASH_REMATCH[4]:-${BASH_REMATCH[2]}}
if ((first < 1 || last > 65535 || last < first || last - first >= 256)); then
  echo "haproxy-entrypoint: FFLIGHT_BACKENDS: '$first-$last' is not a range of 1 to 256 ports" >&2
  exit 2
fi

config=/run/haproxy/haproxy.cfg
{
  cat /etc/haproxy/fflight.cfg
  for ((port = first; port <= last; ++port)); do
    printf '    server replica-%d %s:%d\n' "$port" "$host" "$port"
  done
} > "$config"
haproxy -c -q -f "$config"
exec haproxy -db -f "$config" "$@"
