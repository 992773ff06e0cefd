#!/bin/bash
# Writes HAProxy's configuration, /etc/haproxy/fflight.cfg with one server
# line per port of FFLIGHT_BACKENDS (HOST:FIRST-LAST), or with
# FFLIGHT_BACKENDS_DNS (NAME:PORT, in a swarm) server slots filled from
# Docker's DNS, and runs HAProxy in the foreground. FFLIGHT_BACKEND_TLS_CA
# (a CA file): the replicas serve TLS, and the health checks speak it.
# `show stat` and `show servers state` on its stats socket,
# /run/haproxy/admin.sock, tell which replicas are up.
set -euo pipefail

config=/run/haproxy/haproxy.cfg
base=/etc/haproxy/fflight.cfg
if [[ -n ${FFLIGHT_BACKEND_TLS_CA:-} ]]; then
  # The replicas serve TLS (docker/compose.tls.yml): client sessions pass
  # through untouched (TCP mode, no `ssl` on the server lines), and the
  # health check opens a TLS session of its own, verifying the replica's
  # certificate against this CA, before its `health` request.
  if [[ ! -r $FFLIGHT_BACKEND_TLS_CA ]]; then
    echo "haproxy-entrypoint: FFLIGHT_BACKEND_TLS_CA: cannot read '$FFLIGHT_BACKEND_TLS_CA'" >&2
    exit 2
  fi
  sed -e 's|^\(    tcp-check connect\)$|\1 ssl|' \
    -e "s|^\(    default-server .*\)$|\1 verify required ca-file $FFLIGHT_BACKEND_TLS_CA|" \
    /etc/haproxy/fflight.cfg >/run/haproxy/fflight-tls.cfg
  grep -q '^    tcp-check connect ssl$' /run/haproxy/fflight-tls.cfg &&
    grep -q "^    default-server .* ca-file " /run/haproxy/fflight-tls.cfg ||
    { echo "haproxy-entrypoint: fflight.cfg has no 'tcp-check connect' or 'default-server' line to make TLS" >&2; exit 2; }
  base=/run/haproxy/fflight-tls.cfg
fi
if [[ -n ${FFLIGHT_BACKENDS_DNS:-} ]]; then
  # Swarm (docker/stack.yml): the replicas are the addresses Docker's DNS
  # gives for NAME (tasks.fflightd), resolved again every second; up to
  # FFLIGHT_MAX_REPLICAS server slots follow scaling and replaced tasks.
  if [[ ! $FFLIGHT_BACKENDS_DNS =~ ^([A-Za-z0-9._-]+):([0-9]+)$ ]]; then
    echo "haproxy-entrypoint: FFLIGHT_BACKENDS_DNS: expected NAME:PORT, got '$FFLIGHT_BACKENDS_DNS'" >&2
    exit 2
  fi
  slots=${FFLIGHT_MAX_REPLICAS:-16}
  if [[ ! $slots =~ ^[0-9]+$ ]] || ((slots < 1 || slots > 256)); then
    echo "haproxy-entrypoint: FFLIGHT_MAX_REPLICAS: '$slots' is not 1 to 256" >&2
    exit 2
  fi
  {
    printf 'resolvers docker\n    nameserver dns 127.0.0.11:53\n    resolve_retries 3\n'
    printf '    timeout resolve 1s\n    timeout retry 1s\n    hold valid 1s\n    hold obsolete 1s\n'
    printf '    accepted_payload_size 8192\n\n'
    cat "$base"
    printf '    server-template replica- %d %s resolvers docker init-addr none\n' "$slots" "$FFLIGHT_BACKENDS_DNS"
  } > "$config"
else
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
  {
    cat "$base"
    for ((port = first; port <= last; ++port)); do
      printf '    server replica-%d %s:%d\n' "$port" "$host" "$port"
    done
  } > "$config"
fi
haproxy -c -q -f "$config"
exec haproxy -db -f "$config" "$@"
