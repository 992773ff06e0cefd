#!/usr/bin/env bash
# The docker images and the compose stack end to end, on this machine:
#
#   1. a Docker engine: the one running, else ../shared/docker/local-engine.sh
#      starts one (no bridge network: everything uses the host's, on 127.0.0.1);
#   2. builds both images, starts N fflightd replicas (default 3) behind
#      HAProxy, and waits until every replica and the balancer are healthy;
#   3. fflight verify and a short fflight bench through the balancer, which
#      must reach every replica;
#   4. a 10 s bench through the balancer with one replica killed 3 s in: the
#      bench completes, its errors are at most the jobs in flight on that
#      replica (one per connection it had), the balancer marks it down and a
#      follow-up bench has no errors and sends it nothing;
#   5. restarts the killed replica (PoCL's kernels come from the cache volume)
#      and checks it is back in rotation;
#   6. runs the stack again with TLS end to end (docker/compose.tls.yml,
#      test certificates from scripts/make_test_certs.sh): the health checks
#      over TLS, fflight verify and a bench through the balancer, and a
#      plaintext client refused by the replicas behind it;
#   7. tears everything down (containers, network, volumes, and the engine if
#      this script started it), prints PASS or FAIL and the duration, and
#      exits non-zero on any failure. The images stay in the engine, with
#      fflight-build:latest (the build stage): the next run's build cache.
#
# Environment: FFLIGHT_REPLICAS (3, at least 2), FFLIGHT_LB_PORT (7850) and
# FFLIGHT_PORTS (7851-7866), the ports on 127.0.0.1 (not compose.yml's
# defaults, so that a stack already running there is left alone);
# FFLIGHT_TEST_NO_BUILD=1 uses the images as they are;
# FFLIGHT_TEST_IMAGES_ONLY=1 only starts the engine (left running) and
# builds the images;
# FFLIGHT_DOCKER_BUILD_TREE=DIR puts the binaries of that build tree (built
# on this Debian 12 machine) in the image instead of compiling them again
# in it (docker/prebuilt.Dockerfile; .ci/run passes build/).
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
shared="$root/../shared"

export FFLIGHT_REPLICAS=${FFLIGHT_REPLICAS:-3}
export FFLIGHT_LB_PORT=${FFLIGHT_LB_PORT:-7850}
export FFLIGHT_PORTS=${FFLIGHT_PORTS:-7851-7866}
project=fflighttest
((FFLIGHT_REPLICAS >= 2)) || { echo "docker/test.sh: FFLIGHT_REPLICAS must be at least 2 (one is killed)" >&2; exit 2; }
lb="127.0.0.1:$FFLIGHT_LB_PORT"
concurrency=12

started=$SECONDS
step_started=$SECONDS
tmp="$(mktemp -d)"
engine_started=0
images_only=0
compose=()
step_name="setup"

log() { printf '[docker/test.sh %4ds] %s\n' "$((SECONDS - started))" "$*" >&2; }
step() {
  step_name=$1
  step_started=$SECONDS
  log "== $1"
}
fail() {
  log "FAIL: $*"
  exit 1
}

cleanup() {
  local rc=$?
  trap - EXIT
  set +e
  if ((rc != 0)) && ((${#compose[@]})); then
    log "the stack's last log lines:"
    "${compose[@]}" logs --no-color --tail 30 >&2 2>&1
  fi
  if ((${#compose[@]})); then
    "${compose[@]}" down --volumes --remove-orphans --timeout 10 >"$tmp/down.log" 2>&1 ||
      { log "compose down failed:"; cat "$tmp/down.log" >&2; rc=1; }
    local left
    left=$(docker ps -aq --filter "label=com.docker.compose.project=$project")
    if [[ -n $left ]]; then
      log "containers left behind: $left"
      rc=1
    fi
  fi
  if ((engine_started)); then
    "$shared/docker/local-engine.sh" stop || rc=1
  fi
  rm -rf "$tmp"
  if ((rc == 0 && images_only)); then
    log "images built (FFLIGHT_TEST_IMAGES_ONLY=1; the engine is left running) in $((SECONDS - started)) s"
  elif ((rc == 0)); then
    log "PASS: docker images, $FFLIGHT_REPLICAS replicas behind HAProxy, a replica killed under load, TLS end to end ($((SECONDS - started)) s)"
  else
    log "FAIL at step '$step_name' ($((SECONDS - started)) s)"
  fi
  exit "$rc"
}
trap cleanup EXIT

# ---- 1. the engine and compose -------------------------------------------------------------
step "engine"
if ! docker info >/dev/null 2>&1; then
  [[ -x $shared/docker/local-engine.sh ]] || fail "no Docker engine, and no $shared/docker/local-engine.sh"
  engine_env=$("$shared/docker/local-engine.sh" 2>"$tmp/engine.log") ||
    { cat "$tmp/engine.log" >&2; fail "local-engine.sh failed"; }
  cat "$tmp/engine.log" >&2
  eval "$engine_env"
  # Stop it at the end only if it was not already running.
  if grep -q "starting dockerd" "$tmp/engine.log"; then engine_started=1; fi
  docker info >/dev/null 2>&1 || fail "the engine does not answer at $DOCKER_HOST"
fi
log "engine: $(docker version --format '{{.Server.Version}}' 2>/dev/null)${DOCKER_HOST:+ at $DOCKER_HOST}"
if docker compose version >/dev/null 2>&1; then
  compose=(docker compose)
elif command -v docker-compose >/dev/null 2>&1; then
  compose=(docker-compose)
else
  log "installing docker-compose (Debian's package)"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq >&2
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends docker-compose >&2
  compose=(docker-compose)
fi
compose+=(-f "$here/compose.yml" -p "$project")
log "compose: $("${compose[@]}" version --short 2>/dev/null || echo "${compose[*]}")"
command -v python3 >/dev/null || fail "python3 is needed to read the bench reports"
command -v ss >/dev/null || fail "ss (iproute2) is needed to count connections"

# ---- helpers -------------------------------------------------------------------------------
# fflight from the image, run in a replica that is not the one killed (a
# `docker run` of its own would copy the whole image with the vfs driver).
fflight() { docker exec "$client" fflight "$@"; }

replicas() { "${compose[@]}" ps -q fflightd; }
balancer() { "${compose[@]}" ps -q haproxy; }
health() { docker inspect --format '{{if .State.Health}}{{.State.Health.Status}}{{else}}{{.State.Status}}{{end}}' "$1"; }
# HAProxy's statistics (CSV: pxname,svname,qcur,qmax,scur,smax,slim,stot,... field 18 status).
haproxy_stat() {
  docker exec "${lb_id:-$(balancer)}" sh -c 'echo "show stat" | socat -t 2 - UNIX-CONNECT:/run/haproxy/admin.sock'
}
# The replica servers HAProxy has UP, one name (replica-PORT) a line.
servers_up() { haproxy_stat | awk -F, '$1 == "fflightd" && $2 ~ /^replica-/ && $18 ~ /^UP/ { print $2 }'; }
# A field of one server's line: 5 scur (sessions now), 8 stot (sessions in all), 18 status.
server_field() { haproxy_stat | awk -F, -v s="$1" -v f="$2" '$1 == "fflightd" && $2 == s { print $f }'; }
replica_address() { docker exec "$1" cat /run/fflightd/address; }
# Established TCP connections to a port of this host (everything is on the
# host's network), at once: under load a `docker exec` takes seconds.
connections_to() { ss -Htn state established "( dport = :$1 )" | wc -l; }

# Waits until every replica and the balancer are healthy and HAProxy has
# FFLIGHT_REPLICAS servers up; $1 is the time allowed in seconds.
wait_healthy() {
  local deadline=$((SECONDS + $1)) ids states up
  while :; do
    mapfile -t ids < <(replicas)
    states=""
    for id in "${ids[@]}" "$(balancer)"; do states+="$(health "$id") "; done
    up=$(servers_up 2>/dev/null | wc -l)
    if ((${#ids[@]} == FFLIGHT_REPLICAS)) && [[ $states =~ ^(healthy )+$ ]] && ((up == FFLIGHT_REPLICAS)); then
      return 0
    fi
    [[ $states == *exited* || $states == *dead* ]] && fail "a container exited: $states"
    ((SECONDS < deadline)) || fail "not healthy after $1 s: ${#ids[@]} replicas, states: $states; HAProxy has $up up"
    sleep 1
  done
}

# json FILE EXPRESSION: evaluates a Python expression over the report `r`.
json() { python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$1" "$2"; }
errors_of() { json "$1" 'sum(r["errors"].values())'; }
summary_of() {
  json "$1" '"%d jobs (%.0f/s), errors %s, %d reconnects, p99 %.2f ms" % (r["jobs"], r["jobs_per_s"], r["errors"] or 0, r["reconnects"], r["latency_ms"]["p99"])'
}

# ---- 2. build, start, wait ------------------------------------------------------------------
step "build the images"
if [[ ${FFLIGHT_TEST_NO_BUILD:-0} == 1 ]]; then
  log "FFLIGHT_TEST_NO_BUILD=1: using the images as they are"
elif [[ -n ${FFLIGHT_DOCKER_BUILD_TREE:-} ]]; then
  # The binaries of a build tree of this machine in the runtime stage
  # (docker/prebuilt.Dockerfile): the image without a compile of its own.
  tree=$(cd "$FFLIGHT_DOCKER_BUILD_TREE" && pwd) || fail "FFLIGHT_DOCKER_BUILD_TREE: no directory $FFLIGHT_DOCKER_BUILD_TREE"
  [[ -x $tree/server/fflightd && -x $tree/client/fflight ]] ||
    fail "FFLIGHT_DOCKER_BUILD_TREE: $tree has no server/fflightd and client/fflight (build it first)"
  cmake --install "$tree" --prefix "$tmp/prebuilt" --strip >"$tmp/build.log" 2>&1 ||
    { cat "$tmp/build.log" >&2; fail "cmake --install $tree failed"; }
  install -m 755 "$here/entrypoint.sh" "$tmp/prebuilt/bin/fflightd-entrypoint"
  docker build --network host --target runtime -t fflight-runtime:latest -f "$here/Dockerfile" "$root" \
    >>"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log" >&2; fail "the image build (runtime stage) failed"; }
  docker build --network host -t fflight:latest -f "$here/prebuilt.Dockerfile" "$tmp/prebuilt" \
    >>"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log" >&2; fail "the image build (prebuilt binaries) failed"; }
  "${compose[@]}" build haproxy >>"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log" >&2; fail "the HAProxy image build failed"; }
  docker image prune -f >/dev/null 2>&1 || true
  log "built in $((SECONDS - step_started)) s, fflightd and fflight from $tree"
else
  # The build stage first, tagged, so that the prune below keeps it: it is
  # the compile's cache (the legacy builder's cache is the images in the
  # store). Then the images of compose.yml, the runtime stage from the cache.
  docker build --network host --target build -t fflight-build:latest -f "$here/Dockerfile" "$root" \
    >"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log" >&2; fail "the image build (build stage) failed"; }
  "${compose[@]}" build >>"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log" >&2; fail "the image build failed"; }
  # The images that the new ones replaced (untagged now); with the vfs
  # driver each costs its full size on disk.
  docker image prune -f >/dev/null 2>&1 || true
  log "built in $((SECONDS - step_started)) s"
fi
log "images: $(docker image ls --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep -E '^fflight(-haproxy)?:latest' | tr '\n' ' ')"
if [[ ${FFLIGHT_TEST_IMAGES_ONLY:-0} == 1 ]]; then
  # The engine stays up for the run that uses these images (.ci/run starts
  # this beside the sanitizer builds: the engine's base image and the
  # images' package layers are mostly downloads and disk).
  engine_started=0
  images_only=1
  exit 0
fi

step "start $FFLIGHT_REPLICAS replicas and HAProxy"
"${compose[@]}" down --volumes --remove-orphans --timeout 5 >/dev/null 2>&1 || true
"${compose[@]}" up -d --no-build >"$tmp/up.log" 2>&1 || { cat "$tmp/up.log" >&2; fail "compose up failed"; }
wait_healthy 240
first_start=$((SECONDS - step_started))
victim=$(replicas | sed -n 1p)
client=$(replicas | tail -n 1)
lb_id=$(balancer)
log "healthy in $first_start s (a first start builds PoCL's kernels); HAProxy has up: $(servers_up | tr '\n' ' ')"
# Not root: the user of the replica's processes (its init and fflightd).
uid=$(docker exec "$client" cat /proc/1/status | awk '/^Uid:/ { print $2 }')
[[ -n $uid && $uid != 0 ]] || fail "the replicas run as uid '$uid', not an unprivileged user"
log "replicas run as uid $uid; healthcheck: $(docker inspect --format '{{join .Config.Healthcheck.Test " "}}' "$client" | cut -c1-80)"

# ---- 3. verify and bench through the balancer ------------------------------------------------
step "verify and bench through the balancer"
fflight verify --server "$lb" --jobs 20 --vertices 2000 >"$tmp/verify.txt" 2>&1 ||
  { cat "$tmp/verify.txt" >&2; fail "fflight verify through the balancer failed"; }
grep -q PASS "$tmp/verify.txt" || { cat "$tmp/verify.txt" >&2; fail "fflight verify did not PASS"; }
log "verify: $(grep -m1 PASS "$tmp/verify.txt")"
declare -A before
for s in $(servers_up); do before[$s]=$(server_field "$s" 8); done
fflight bench --server "$lb" --duration 3 --warmup 0.5 --concurrency "$concurrency" --vertices 1000 --json \
  >"$tmp/bench.json" 2>"$tmp/bench.err" || { cat "$tmp/bench.err" "$tmp/bench.json" >&2; fail "the bench through the balancer failed"; }
log "bench: $(summary_of "$tmp/bench.json")"
[[ $(errors_of "$tmp/bench.json") == 0 ]] || fail "the bench had errors"
for s in "${!before[@]}"; do
  n=$(($(server_field "$s" 8) - ${before[$s]}))
  log "  $s: $n connections"
  ((n > 0)) || fail "HAProxy sent no connection to $s"
done

# ---- 4. kill a replica in the middle of a bench ----------------------------------------------
step "kill a replica under load"
victim_port=$(replica_address "$victim" | sed 's/.*://')
victim_server="replica-$victim_port"
fflight bench --server "$lb" --duration 10 --warmup 1 --concurrency "$concurrency" --vertices 1000 --json \
  >"$tmp/kill.json" 2>"$tmp/kill.err" &
bench_pid=$!
# The bench is running once all its connections are up at HAProxy.
deadline=$((SECONDS + 60))
while :; do
  connections=$(connections_to "$FFLIGHT_LB_PORT")
  ((connections >= concurrency)) && break
  ((SECONDS < deadline)) || fail "the bench's connections did not show up at HAProxy ($connections)"
  kill -0 "$bench_pid" 2>/dev/null || { cat "$tmp/kill.err" >&2; fail "the bench ended before its $concurrency connections were up ($connections)"; }
  sleep 0.1
done
sleep 3
# HAProxy's connections to it: at most one job in flight on each.
victim_sessions=$(connections_to "$victim_port")
victim_total_before=$(server_field "$victim_server" 8)
docker kill "$victim" >/dev/null
log "killed replica $victim_server (${victim:0:12}) with $victim_sessions of the bench's $concurrency connections"
status=0
wait "$bench_pid" || status=$?
cat "$tmp/kill.err" >&2
[[ -s $tmp/kill.json ]] || fail "the bench wrote no report (exit $status)"
log "bench with the kill: $(summary_of "$tmp/kill.json")"
jobs=$(json "$tmp/kill.json" 'r["jobs"]')
errors=$(errors_of "$tmp/kill.json")
reconnects=$(json "$tmp/kill.json" 'r["reconnects"]')
other=$(json "$tmp/kill.json" '",".join(k for k in r["errors"] if k != "connection_error")')
((jobs > 0)) || fail "the bench did no job"
[[ -z $other ]] || fail "errors other than the killed connections': $other"
# A connection the bench reopens in the few milliseconds between the kill and HAProxy
# marking the replica down can still be sent to it (the dying process's listening socket
# accepts it, so it is no connect failure to redispatch) and loses its one job. Every
# error must be one of those or one of the connections the kill broke.
late_sessions=$(($(server_field "$victim_server" 8) - victim_total_before))
((errors <= victim_sessions + late_sessions)) ||
  fail "$errors errors, more than the $victim_sessions jobs at most in flight on the killed replica and the $late_sessions connections HAProxy sent it after the kill"
((late_sessions == 0)) || log "HAProxy sent the killed replica $late_sessions connection(s) before it marked it down"
((reconnects >= 1)) || fail "the bench did not reconnect"
((reconnects <= concurrency)) || fail "$reconnects reconnects for $concurrency connections"

# The balancer took it out, and sends it nothing more.
state=$(server_field "$victim_server" 18)
[[ $state == DOWN* ]] || fail "HAProxy has $victim_server $state, not DOWN"
# (The log is read into a file first: with pipefail, 'docker logs | grep -q' fails when grep
# exits at its first match and docker logs dies of SIGPIPE.)
deadline=$((SECONDS + 10))
until docker logs "$(balancer)" >"$tmp/haproxy.log" 2>&1 && grep -q "$victim_server is DOWN" "$tmp/haproxy.log"; do
  ((SECONDS < deadline)) || fail "HAProxy's log has no '$victim_server is DOWN'"
  sleep 0.5
done
log "HAProxy: $victim_server is $state; up: $(servers_up | tr '\n' ' ')"
sent_before=$(server_field "$victim_server" 8)
fflight bench --server "$lb" --duration 2 --warmup 0.2 --concurrency "$concurrency" --vertices 1000 --json \
  >"$tmp/after.json" 2>"$tmp/after.err" || { cat "$tmp/after.err" "$tmp/after.json" >&2; fail "the bench after the kill failed"; }
log "bench after the kill: $(summary_of "$tmp/after.json")"
[[ $(errors_of "$tmp/after.json") == 0 ]] || fail "the bench after the kill had errors"
(($(server_field "$victim_server" 8) == sent_before)) || fail "HAProxy still sent connections to $victim_server"

# ---- 5. the killed replica restarts from the kernel cache ------------------------------------
step "restart the killed replica"
[[ $(docker inspect --format '{{.State.Running}}' "$victim") == false ]] ||
  log "(the engine restarted it by itself)"
docker start "$victim" >/dev/null
wait_healthy 120
victim_server="replica-$(replica_address "$victim" | sed 's/.*://')"
log "restarted and healthy in $((SECONDS - step_started)) s (first start: $first_start s); HAProxy has up: $(servers_up | tr '\n' ' ')"
sent_before=$(server_field "$victim_server" 8)
fflight bench --server "$lb" --duration 2 --warmup 0.2 --concurrency "$concurrency" --vertices 1000 --json \
  >"$tmp/back.json" 2>"$tmp/back.err" || { cat "$tmp/back.err" "$tmp/back.json" >&2; fail "the bench after the restart failed"; }
log "bench after the restart: $(summary_of "$tmp/back.json")"
(($(server_field "$victim_server" 8) > sent_before)) || fail "HAProxy sent nothing to the restarted $victim_server"

# ---- 6. the same stack with TLS end to end (docker/compose.tls.yml) ----------------------------
step "TLS end to end"
certs="$tmp/certs"
"$root/scripts/make_test_certs.sh" "$certs" >/dev/null
# Compose outside a swarm mounts file secrets with their host owner and mode:
# the replicas' user (uid 10001) must own the key; the rest is public.
if [[ $(id -u) -eq 0 ]]; then chown 10001 "$certs/server.key"; else sudo chown 10001 "$certs/server.key"; fi
chmod 0644 "$certs/server.pem" "$certs/ca.pem"
tls_compose=("${compose[@]}" -f "$here/compose.tls.yml")
lb_id=""  # the balancer is recreated too
FFLIGHT_CERTS="$certs" "${tls_compose[@]}" up -d --no-build >"$tmp/up-tls.log" 2>&1 ||
  { cat "$tmp/up-tls.log" >&2; fail "compose up with compose.tls.yml failed"; }
wait_healthy 120
client=$(replicas | tail -n 1)
lb_id=$(balancer)
log "TLS: healthy in $((SECONDS - step_started)) s (the image's health check and HAProxy's over TLS); up: $(servers_up | tr '\n' ' ')"
ca=(--tls-ca /run/secrets/fflight_ca)
fflight verify --server "$lb" "${ca[@]}" --jobs 10 --vertices 2000 >"$tmp/verify-tls.txt" 2>&1 ||
  { cat "$tmp/verify-tls.txt" >&2; fail "fflight verify over TLS through the balancer failed"; }
log "TLS verify: $(tail -n 1 "$tmp/verify-tls.txt")"
fflight bench --server "$lb" "${ca[@]}" --duration 2 --warmup 0.2 --concurrency "$concurrency" --vertices 1000 --json \
  >"$tmp/tls.json" 2>"$tmp/tls.err" || { cat "$tmp/tls.err" "$tmp/tls.json" >&2; fail "the bench over TLS failed"; }
log "TLS bench: $(summary_of "$tmp/tls.json")"
[[ $(errors_of "$tmp/tls.json") == 0 ]] || fail "the bench over TLS had errors"
# The session is end to end: through the balancer a plaintext client is
# refused by the replica (HAProxy does not terminate TLS), quickly.
plain_started=$SECONDS
if fflight health --timeout 5 --server "$lb" >"$tmp/plain.txt" 2>&1; then
  cat "$tmp/plain.txt" >&2
  fail "a plaintext health request through the balancer was answered: TLS is not end to end"
fi
((SECONDS - plain_started <= 6)) || fail "the plaintext client took $((SECONDS - plain_started)) s to be refused"
log "TLS: a plaintext client through the balancer is refused: $(tail -n 1 "$tmp/plain.txt")"

step "tear down"
