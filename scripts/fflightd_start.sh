# Sourced by the scripts that run an fflightd of their own on 127.0.0.1
# (bench.sh, soak.sh, compare_servers.sh):
#
#   fflightd_start NAME LOG [--prefix CMD...] -- FFLIGHTD [ARGS...]
#
# starts `[CMD...] FFLIGHTD --listen 127.0.0.1:0 ARGS...` in the background,
# its stderr to LOG, waits for its "listening on HOST:PORT" line and sets
# started_pid and started_address; NAME prefixes the messages. It exits the
# calling script when the server dies first or never says where it listens.
#
#   fflightd_wait_ready NAME FFLIGHT ADDRESS PID [FFLIGHT ARGS...]
#
# waits (60 s at most) until `fflight health` says ready.
fflightd_start() {
  local name=$1 log=$2 listen_out
  shift 2
  local prefix=()
  if [[ ${1:-} == --prefix ]]; then
    shift
    while [[ $1 != -- ]]; do prefix+=("$1"); shift; done
  fi
  [[ ${1:-} == -- ]] && shift
  listen_out=$(mktemp)
  "${prefix[@]}" "$@" --listen 127.0.0.1:0 >"$listen_out" 2>"$log" &
  started_pid=$!
  started_address=""
  for _ in $(seq 600); do
    started_address=$(sed -n 's/^listening on //p' "$listen_out")
    [[ -n $started_address ]] && break
    if ! kill -0 "$started_pid" 2>/dev/null; then
      echo "$name: fflightd exited:" >&2
      cat "$log" >&2
      rm -f "$listen_out"
      exit 1
    fi
    sleep 0.1
  done
  rm -f "$listen_out"
  [[ -n $started_address ]] || { echo "$name: fflightd did not report its address" >&2; exit 1; }
}

fflightd_wait_ready() {
  local name=$1 client=$2 address=$3 pid=$4
  shift 4
  for _ in $(seq 600); do
    if "$client" health --server "$address" "$@" >/dev/null 2>&1; then return 0; fi
    kill -0 "$pid" 2>/dev/null || { echo "$name: fflightd exited" >&2; exit 1; }
    sleep 0.1
  done
  echo "$name: fflightd at $address never became healthy" >&2
  exit 1
}
