#!/bin/bash
# The fflight image's entry point.
#
# With no arguments, or options only, it runs fflightd with them (and the
# FFLIGHT_* environment), and writes the address fflightd listens on, from
# its "listening on HOST:PORT" line, to $FFLIGHT_ADDRESS_FILE for the
# HEALTHCHECK: FFLIGHT_LISTEN may be a port range, from which replicas that
# share the host's network each take the first free port.
#
# Anything else is run as a command, e.g. `fflight verify --server ...`.
set -euo pipefail

if [[ $# -gt 0 && $1 != -* ]]; then
  exec "$@"
fi

address_file=${FFLIGHT_ADDRESS_FILE:-/run/fflightd/address}
rm -f "$address_file"
# fflightd keeps the process (and its signals); its stdout passes through a
# reader that copies it and notes the address.
exec fflightd "$@" > >(
  while IFS= read -r line; do
    printf '%s\n' "$line"
    if [[ $line == "listening on "* ]]; then
      printf '%s\n' "${line#listening on }" > "$address_file.new"
      mv -f "$address_file.new" "$address_file"
    fi
  done
)
