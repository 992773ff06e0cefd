#!/usr/bin/env bash
# docker/stack.yml on a Docker Swarm of several nodes, all on this machine:
#
#   1. nodes: each a dockerd of its own (Debian's docker.io) in namespaces
#      made for the test: network, mount, UTS (its host name) and PID (so
#      that killing the node's first process stops the whole node, its
#      containers too); the nodes' networks joined by a bridge in one more
#      namespace, on addresses of the test's own (FFLIGHT_SWARM_NET, a /24);
#   2. the images docker/test.sh built, from the local engine
#      (../shared/docker/local-engine.sh) into every node (`docker save |
#      docker load`: no registry), and two made from them: fflight:v2 (the
#      same binaries, a new tag to roll out) and fflight:unhealthy (its
#      health check fails);
#   3. a swarm (the first node the manager), the token as a Docker secret,
#      and the stack deployed; checks replicas on every node, HAProxy with
#      every replica up, fflight verify through it, and one mesh lit in
#      chunks over several connections through it (so on several replicas)
#      equal to the mesh lit whole;
#   4. under load from fflight bench through HAProxy (run in the first
#      node's network namespace), step by step: scale 3 -> 5 -> 2; roll out
#      fflight:v2 (start-first, the drain and bench's handling of the
#      server's draining notice: no job may fail); roll out fflight:unhealthy
#      (the swarm rolls back by itself: no job may fail); kill one replica's
#      fflightd and then stop a whole node (the swarm replaces them; only
#      jobs in flight on them may fail, as connection_error, and bench
#      reconnects);
#   5. removes the stack; then (FFLIGHT_SWARM_TLS=1, the default) deploys it
#      again with docker/stack.tls.yml (TLS end to end, test certificates
#      as Docker secrets): verify over TLS through HAProxy, a plaintext
#      client refused, and new certificates rolled out under load (no job
#      may fail; the replicas then serve the new one);
#   6. leaves the swarm, stops the nodes and removes everything it made
#      (namespaces, links, state), whatever failed.
# Each step prints its figures: jobs, errors, reconnects, drained
# connections, jobs sent again, and the time the swarm took to converge.
# Exits non-zero on any failure.
#
# Environment: FFLIGHT_SWARM_NODES (3: 5 replicas at most 2 a node need 3), FFLIGHT_SWARM_NET (10.213.7: the
# nodes are .1, .2, ...), FFLIGHT_SWARM_DIR (/var/tmp/fflight-swarm: the
# nodes' state, removed at the end), FFLIGHT_SWARM_KEEP=1 leaves the swarm
# running for a look (then run this script with `clean` to remove it).
# Needs root (namespaces), the local engine's fflight:latest and
# fflight-haproxy:latest (docker/test.sh builds them), and build/'s fflight.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
shared="$root/../shared"

nodes=${FFLIGHT_SWARM_NODES:-3}
net=${FFLIGHT_SWARM_NET:-10.213.7}
dir=${FFLIGHT_SWARM_DIR:-/var/tmp/fflight-swarm}
prefix=fflsw  # namespaces fflsw1.., fflswhub; links fflswN-h (hub side)
stack=fflight
lb_port=7800
concurrency=8
fflight_bin="$root/build/client/fflight"

started=$SECONDS
tmp="$(mktemp -d)"
step_name="setup"
log() { printf '[docker/swarm-test.sh %4ds] %s\n' "$((SECONDS - started))" "$*" >&2; }
step() {
  step_name=$1
  log "== $1"
}
fail() {
  log "FAIL ($step_name): $*"
  exit 1
}

# ---- the nodes ---------------------------------------------------------------------------------
node_sock() { echo "unix://$dir/n$1/docker.sock"; }
dk() { # dk N docker-args...: the docker CLI on node N
  local n=$1
  shift
  DOCKER_HOST=$(node_sock "$n") docker "$@"
}
manager() { dk 1 "$@"; }
# The node's first process (its PID namespace's init), as the host sees it.
node_init() { pgrep -P "$(cat "$dir/n$1/unshare.pid" 2>/dev/null || echo 0)" 2>/dev/null | head -n 1; }
in_node_net() { # in_node_net N command...: in node N's network namespace
  local n=$1
  shift
  nsenter --net="/run/netns/$prefix$n" "$@"
}

# In a subshell of its own, where a failing step does not stop the others.
teardown() (
  set +e
  local n
  for n in $(seq "$nodes"); do
    [[ -S $dir/n$n/docker.sock ]] && timeout 20 env DOCKER_HOST="$(node_sock "$n")" docker swarm leave --force >/dev/null 2>&1
  done
  for n in $(seq "$nodes"); do
    local init
    init=$(node_init "$n")
    [[ -n $init ]] && kill -9 "$init" 2>/dev/null
  done
  for n in $(seq "$nodes"); do
    local init
    for _ in $(seq 50); do
      init=$(node_init "$n")
      [[ -z $init ]] && break
      sleep 0.2
    done
  done
  for n in $(seq "$nodes"); do ip netns del "$prefix$n" 2>/dev/null; done
  ip netns del "${prefix}hub" 2>/dev/null
  # Everything a node mounted lived in its own mount namespace, gone with it.
  rm -rf "$dir"
)

cleanup() {
  local rc=$?
  trap - EXIT
  set +e
  if ((rc != 0)) && [[ -S $dir/n1/docker.sock ]]; then
    log "the services' last states:"
    manager service ps --no-trunc "${stack}_fflightd" "${stack}_haproxy" 2>&1 | tail -20 >&2
    log "fflightd's last log lines:"
    manager service logs --no-trunc --tail 10 "${stack}_fflightd" 2>&1 | tail -20 >&2
    for n in $(seq "$nodes"); do
      log "node $n's dockerd log, last lines:"
      tail -n 15 "$dir/n$n/dockerd.log" >&2 2>/dev/null
    done
  fi
  jobs -p | xargs -r kill 2>/dev/null
  if [[ ${FFLIGHT_SWARM_KEEP:-0} == 1 && $rc == 0 ]]; then
    log "FFLIGHT_SWARM_KEEP=1: the swarm stays (DOCKER_HOST=$(node_sock 1)); '$0 clean' removes it"
  else
    teardown
  fi
  rm -rf "$tmp"
  if ((rc == 0)); then
    log "PASS in $((SECONDS - started)) s"
  else
    log "FAIL in $((SECONDS - started)) s (at: $step_name)"
  fi
  exit "$rc"
}

if [[ ${1:-} == clean ]]; then
  teardown
  exit 0
fi

((nodes >= 2)) || { echo "docker/swarm-test.sh: FFLIGHT_SWARM_NODES must be at least 2" >&2; exit 2; }
[[ $net =~ ^[0-9]+\.[0-9]+\.[0-9]+$ ]] || { echo "docker/swarm-test.sh: FFLIGHT_SWARM_NET: expected A.B.C, got '$net'" >&2; exit 2; }
((EUID == 0)) || { echo "docker/swarm-test.sh: needs root (network, mount and PID namespaces)" >&2; exit 2; }
[[ -x $fflight_bin ]] || { echo "docker/swarm-test.sh: no $fflight_bin (build the project first)" >&2; exit 2; }
for tool in ip nsenter unshare /usr/sbin/dockerd docker python3; do
  command -v "$tool" >/dev/null || { echo "docker/swarm-test.sh: '$tool' not found (docker.io, iproute2, util-linux)" >&2; exit 2; }
done
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
# A run that was killed before its cleanup left its nodes: they go first.
if [[ -e $dir || -e /run/netns/${prefix}1 ]]; then
  log "removing what an earlier run left ($dir, namespaces $prefix*)"
  teardown
fi
mkdir -p "$dir"

step "the images, from the local engine"
eval "$("$shared/docker/local-engine.sh")"
for image in fflight:latest fflight-haproxy:latest; do
  docker image inspect "$image" >/dev/null 2>&1 || fail "the local engine has no $image: run docker/test.sh (or FFLIGHT_TEST_IMAGES_ONLY=1 docker/test.sh) first"
done
# v2: the same binaries under a new tag, told apart by a label. unhealthy:
# its health check fails within seconds of its start.
printf 'FROM fflight:latest\nLABEL org.fflight.test=v2\n' |
  docker build -q -t fflight:v2 - >/dev/null 2>"$tmp/build.log" || fail "building fflight:v2"
printf 'FROM fflight:latest\nLABEL org.fflight.test=unhealthy\nHEALTHCHECK --interval=1s --timeout=2s --start-period=1s --retries=2 CMD exit 1\n' |
  docker build -q -t fflight:unhealthy - >/dev/null 2>>"$tmp/build.log" || fail "building fflight:unhealthy"
docker save fflight:latest fflight:v2 fflight:unhealthy fflight-haproxy:latest >"$dir/images.tar" || fail "docker save"
log "images saved: $(du -h "$dir/images.tar" | cut -f1)"

step "$nodes nodes in namespaces of their own, on $net.0/24"
# overlay2 where the kernel mounts overlayfs on this disk (image layers shared, not copied into
# every container as vfs does: faster starts, and gigabytes less to remove), else vfs.
driver=vfs
probe="$dir/overlay-probe"
mkdir -p "$probe"/{lower,upper,work,merged}
if mount -t overlay overlay -o "lowerdir=$probe/lower,upperdir=$probe/upper,workdir=$probe/work" "$probe/merged" 2>/dev/null; then
  umount "$probe/merged"
  driver=overlay2
fi
rm -rf "$probe"
ip netns add "${prefix}hub"
ip -n "${prefix}hub" link add br0 type bridge
ip -n "${prefix}hub" link set br0 up
for n in $(seq "$nodes"); do
  ns=$prefix$n
  ip netns add "$ns"
  ip -n "$ns" link set lo up
  ip link add "$ns-h" type veth peer name eth0 netns "$ns"
  ip link set "$ns-h" netns "${prefix}hub"
  ip -n "${prefix}hub" link set "$ns-h" master br0 up
  ip -n "$ns" addr add "$net.$n/24" dev eth0
  ip -n "$ns" link set eth0 up
  mkdir -p "$dir/n$n"
  # Its own containerd too: /run/containerd hidden in its mount namespace.
  nsenter --net="/run/netns/$ns" unshare --mount --uts --pid --fork --mount-proc bash -c '
    hostname "$1"
    mkdir -p /run/containerd && mount -t tmpfs tmpfs /run/containerd
    /usr/sbin/dockerd --bridge=none --iptables=false --ip6tables=false --storage-driver="$3" \
      --data-root="$2/data" --exec-root="$2/exec" --pidfile="$2/dockerd.pid" -H "unix://$2/docker.sock" \
      >"$2/dockerd.log" 2>&1 </dev/null &
    wait' _ "ffl-node$n" "$dir/n$n" "$driver" </dev/null >/dev/null 2>&1 &
  echo $! >"$dir/n$n/unshare.pid"
done
for n in $(seq "$nodes"); do
  for _ in $(seq 60); do dk "$n" info >/dev/null 2>&1 && break; sleep 0.5; done
  dk "$n" info >/dev/null 2>&1 || fail "node $n's dockerd did not come up"
done
log "nodes up (storage driver $driver); loading the images into each"
loads=()
for n in $(seq "$nodes"); do
  dk "$n" load -q -i "$dir/images.tar" >"$tmp/load$n.log" 2>&1 &
  loads+=($!)
done
for pid in "${loads[@]}"; do wait "$pid" || fail "docker load: $(cat "$tmp"/load*.log)"; done
rm -f "$dir/images.tar"

step "the swarm and the stack"
manager swarm init --advertise-addr "$net.1" --listen-addr "$net.1:2377" >/dev/null
# Heartbeats every 2 s (5 by default): a stopped node is noticed sooner.
manager swarm update --dispatcher-heartbeat 2s >/dev/null
join=$(manager swarm join-token -q worker)
for n in $(seq 2 "$nodes"); do dk "$n" swarm join --token "$join" "$net.1:2377" >/dev/null; done
head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$tmp/token"
manager secret create fflight_token "$tmp/token" >/dev/null
FFLIGHT_LB_PORT=$lb_port manager stack deploy --resolve-image never -c "$here/stack.yml" "$stack" >"$tmp/deploy.log" 2>&1 ||
  { cat "$tmp/deploy.log" >&2; fail "docker stack deploy"; }

lb="127.0.0.1:$lb_port"  # in node 1's network namespace: HAProxy runs on the manager
tls_args=()             # fflight's TLS options, for the TLS stack
fflight() { in_node_net 1 "$fflight_bin" "$@"; }
# HAProxy's `show stat`, through its stats socket in its container.
haproxy_stat() {
  local id
  id=$(manager ps -q --filter "label=com.docker.swarm.service.name=${stack}_haproxy" | head -n 1)
  [[ -n $id ]] || return 1
  manager exec "$id" sh -c 'echo "show stat" | socat -t 2 - UNIX-CONNECT:/run/haproxy/admin.sock'
}
servers_up() { haproxy_stat 2>/dev/null | awk -F, '$1 == "fflightd" && $2 ~ /^replica-/ && $18 ~ /^UP/' | wc -l; }
# Tasks of fflightd running (and healthy, by their container's check) on each node: "node count ...".
running_tasks() { manager service ps -q --filter desired-state=running "${stack}_fflightd" 2>/dev/null | wc -l; }
replicas_by_node() {
  manager service ps --filter desired-state=running --format '{{.Node}} {{.CurrentState}}' "${stack}_fflightd" |
    awk '$2 == "Running" { print $1 }' | sort | uniq -c | awk '{ printf "%s:%s ", $2, $1 }'
}
healthy_replicas() {
  local n c
  local count=0
  for n in $(seq "$nodes"); do
    [[ -S $dir/n$n/docker.sock ]] || continue
    dk "$n" info >/dev/null 2>&1 || continue
    c=$(dk "$n" ps -q --filter "label=com.docker.swarm.service.name=${stack}_fflightd" --filter health=healthy 2>/dev/null | wc -l)
    count=$((count + c))
  done
  echo "$count"
}
# Waits until `want` replicas run healthy, none other is running or starting, and HAProxy has
# them all up; prints the seconds it took.
converge() {
  local want=$1 limit=$2 t0=$SECONDS
  while :; do
    local healthy up tasks
    healthy=$(healthy_replicas)
    up=$(servers_up)
    tasks=$(running_tasks)
    if ((healthy == want && up == want && tasks == want)); then
      echo $((SECONDS - t0))
      return 0
    fi
    ((SECONDS - t0 < limit)) || { log "after $limit s: $healthy healthy, $tasks tasks, HAProxy has $up up"; return 1; }
    sleep 1
  done
}

t=$(converge 3 300) || fail "the stack did not come up: 3 healthy replicas, HAProxy with all 3 up"
log "3 replicas healthy and up in HAProxy in $t s (a first start builds PoCL's kernels on each node): $(replicas_by_node)"
spread_nodes=$(replicas_by_node | wc -w)
((spread_nodes >= 2)) || fail "the replicas are not spread over the nodes: $(replicas_by_node)"
fflight verify --server "$lb" --token-file "$tmp/token" --jobs 20 --vertices 2000 >"$tmp/verify.txt" 2>&1 ||
  { cat "$tmp/verify.txt" >&2; fail "fflight verify through HAProxy"; }
log "verify: $(grep -m1 PASS "$tmp/verify.txt")"
# One mesh (the demo's) lit in chunks over several connections through HAProxy, so on several
# replicas at once: the same file as lit whole.
fflight light --server "$lb" --token-file "$tmp/token" -o "$tmp/whole.ply" >"$tmp/light.txt" 2>&1 &&
  fflight light --server "$lb" --token-file "$tmp/token" --chunk-vertices 20000 --connections 4 \
    -o "$tmp/chunked.ply" >>"$tmp/light.txt" 2>&1 || { cat "$tmp/light.txt" >&2; fail "fflight light through HAProxy"; }
cmp -s "$tmp/whole.ply" "$tmp/chunked.ply" || fail "the mesh lit in chunks through HAProxy differs from the mesh lit whole"
log "fflight light in chunks of 20,000 over 4 connections through HAProxy: the same PLY as whole ($(grep -m1 -o 'chunk(s)[^;]*' "$tmp/light.txt" || true))"

# ---- the steps, each under load ------------------------------------------------------------------
# bench_start NAME: fflight bench through HAProxy until bench_stop (SIGINT: its report covers what
# was measured).
bench_start() {
  bench_name=$1
  # nsenter execs fflight: $! is fflight's own PID, for the SIGINT.
  nsenter --net="/run/netns/${prefix}1" "$fflight_bin" bench --server "$lb" --token-file "$tmp/token" "${tls_args[@]}" \
    --concurrency "$concurrency" --vertices 2000 --duration 600 --warmup 0.5 --timeout 30 --no-progress --json \
    >"$tmp/$1.json" 2>"$tmp/$1.err" &
  bench_pid=$!
  sleep 3  # connected, and some jobs in
}
bench_stop() {
  sleep 2  # load on what the step converged to
  kill -INT "$bench_pid" 2>/dev/null
  wait "$bench_pid" || true
  python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$tmp/$bench_name.json" 2>/dev/null ||
    { cat "$tmp/$bench_name.err" >&2; fail "bench ($bench_name) printed no report"; }
}
# field NAME EXPRESSION over the report `r`.
field() { python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$tmp/$1.json" "$2"; }
errors() { field "$1" 'sum(r["errors"].values())'; }
summary() {
  field "$1" '"%d jobs (%.0f/s), errors %s, %d reconnects, %d drained, %d resent, p99 %.1f ms" % (r["jobs"], r["jobs_per_s"], dict(r["errors"]) or 0, r["reconnects"], r["drained"], r["resent"], r["latency_ms"]["p99"])'
}
# A step that must lose no job.
lossless() {
  log "$1: $(summary "$1"); converged in $2 s"
  (($(field "$1" 'r["jobs"]') > 0)) || fail "no job was answered during the step"
  (($(errors "$1") == 0)) || { cat "$tmp/$1.err" >&2; fail "jobs failed: $(field "$1" 'dict(r["errors"])')"; }
}

# scale_step NAME N: scales fflightd to N under load; no job may fail.
scale_step() {
  bench_start "$1"
  local t0=$SECONDS
  manager service scale --detach=true "${stack}_fflightd=$2" >/dev/null 2>&1
  converge "$2" 240 >/dev/null || fail "not $2 healthy replicas, all up in HAProxy"
  local t=$((SECONDS - t0))
  bench_stop
  lossless "$1" "$t"
  log "  replicas: $(replicas_by_node)"
}
# update_step NAME END N ARGS...: `docker service update ARGS` of fflightd under load, until its
# update state is END (completed, or rollback_completed when the swarm is to roll it back), then N
# healthy replicas; no job may fail.
update_step() {
  local name=$1 end=$2 n=$3 state=""
  shift 3
  bench_start "$name"
  local t0=$SECONDS
  manager service update --detach=true "$@" "${stack}_fflightd" >/dev/null 2>&1 || fail "docker service update $*"
  for _ in $(seq 300); do
    state=$(manager service inspect -f '{{if .UpdateStatus}}{{.UpdateStatus.State}}{{end}}' "${stack}_fflightd")
    [[ $state == "$end" ]] && break
    case $state in
      completed | paused | rollback_completed | rollback_paused) fail "the update ended '$state', not '$end'" ;;
    esac
    sleep 1
  done
  [[ $state == "$end" ]] || fail "the update was not '$end' after 300 s: '$state'"
  converge "$n" 60 >/dev/null || fail "not $n healthy replicas after the update"
  local t=$((SECONDS - t0))
  bench_stop
  lossless "$name" "$t"
}
running_images() {
  manager service ps --filter desired-state=running --format '{{.Image}}' "${stack}_fflightd" | sort -u | tr '\n' ' '
}

step "scale 3 -> 5"
scale_step scale5 5

step "scale 5 -> 2 (three replicas drained)"
scale_step scale2 2

step "roll out fflight:v2 (start-first, one at a time)"
update_step update completed 2 --image fflight:v2
[[ $(running_images) == "fflight:v2 " ]] || fail "the running replicas are $(running_images), not fflight:v2"

step "roll out fflight:unhealthy: the swarm rolls back by itself"
update_step rollback rollback_completed 2 --image fflight:unhealthy
[[ $(running_images) == "fflight:v2 " ]] || fail "after the rollback the running replicas are $(running_images), not fflight:v2"

# A step that may lose the jobs in flight on what was killed, each a connection_error: at most one a
# bench connection (each has one job in flight).
lossy() {
  log "$1: $(summary "$1"); converged in $2 s"
  (($(field "$1" 'r["jobs"]') > 0)) || fail "no job was answered during the step"
  local other
  other=$(field "$1" 'sum(n for code, n in r["errors"].items() if code != "connection_error")')
  ((other == 0)) || fail "errors other than connection_error: $(field "$1" 'dict(r["errors"])')"
  (($(errors "$1") <= concurrency)) || fail "more jobs failed than were in flight: $(field "$1" 'dict(r["errors"])')"
  (($(errors "$1") == 0 || $(field "$1" 'r["reconnects"]') >= 1)) || fail "jobs failed but bench did not reconnect"
}

step "kill one replica's fflightd"
victim_node=$(manager service ps --filter desired-state=running --format '{{.Node}}' "${stack}_fflightd" | sort | tail -n 1)
victim_n=${victim_node#ffl-node}
victim=$(dk "$victim_n" ps -q --filter "label=com.docker.swarm.service.name=${stack}_fflightd" | head -n 1)
[[ -n $victim ]] || fail "no replica found on $victim_node"
bench_start kill
t0=$SECONDS
dk "$victim_n" exec "$victim" bash -c 'for p in /proc/[0-9]*; do [[ $(cat "$p/comm" 2>/dev/null) == fflightd ]] && kill -9 "${p#/proc/}"; done; true'
# Its task fails and the swarm starts another (restart_policy).
for _ in $(seq 60); do
  [[ $(dk "$victim_n" inspect -f '{{.State.Running}}' "$victim" 2>/dev/null) == true ]] || break
  sleep 0.5
done
converge 2 120 >/dev/null || fail "the killed replica was not replaced"
t=$((SECONDS - t0))
bench_stop
lossy kill "$t"

step "stop a whole node"
# A worker that runs a replica, so that the manager (and HAProxy on it) stays.
victim_n=0
for n in $(seq 2 "$nodes"); do
  on_it=$(dk "$n" ps -q --filter "label=com.docker.swarm.service.name=${stack}_fflightd" | wc -l)
  if ((on_it >= 1)); then
    victim_n=$n
    break
  fi
done
((victim_n > 0)) || fail "no worker node runs a replica to lose: $(replicas_by_node)"
bench_start node
t0=$SECONDS
kill -9 "$(node_init "$victim_n")"
for _ in $(seq 90); do
  [[ $(manager node inspect -f '{{.Status.State}}' "ffl-node$victim_n" 2>/dev/null) == down ]] && break
  sleep 1
done
[[ $(manager node inspect -f '{{.Status.State}}' "ffl-node$victim_n") == down ]] || fail "the swarm did not see node $victim_n go down"
down_after=$((SECONDS - t0))
converge 2 180 >/dev/null || fail "the stopped node's replicas were not replaced"
t=$((SECONDS - t0))
bench_stop
log "node $victim_n ran $on_it replica(s); the swarm saw it down after $down_after s"
lossy node "$t"
log "  replicas: $(replicas_by_node)"

step "remove the stack and leave the swarm"
manager stack rm "$stack" >/dev/null
for _ in $(seq 60); do
  [[ -z $(manager service ls -q --filter "label=com.docker.stack.namespace=$stack") ]] && break
  sleep 1
done
[[ -z $(manager service ls -q --filter "label=com.docker.stack.namespace=$stack") ]] || fail "the stack's services are still there"

if [[ ${FFLIGHT_SWARM_TLS:-1} == 1 ]]; then
  step "the stack with TLS end to end (docker/stack.tls.yml), and new certificates rolled out"
  # Another stack name and port: the first one's network and published port may still be going.
  stack=fflighttls
  lb_port=7801
  lb="127.0.0.1:$lb_port"
  "$root/scripts/make_test_certs.sh" "$tmp/certs" >/dev/null
  # A second server certificate from the same CA: the rotation.
  (
    cd "$tmp/certs"
    openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out server2.key 2>/dev/null
    openssl req -new -key server2.key -out server2.csr -subj /CN=localhost 2>/dev/null
    printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth\nsubjectAltName=DNS:localhost,IP:127.0.0.1\n' >server2.ext
    openssl x509 -req -in server2.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 30 -extfile server2.ext \
      -out server2.pem 2>/dev/null
  ) || fail "making the second certificate"
  manager secret create fflight_cert "$tmp/certs/server.pem" >/dev/null
  manager secret create fflight_key "$tmp/certs/server.key" >/dev/null
  manager secret create fflight_ca "$tmp/certs/ca.pem" >/dev/null
  manager secret create fflight_cert_2 "$tmp/certs/server2.pem" >/dev/null
  manager secret create fflight_key_2 "$tmp/certs/server2.key" >/dev/null
  t0=$SECONDS
  FFLIGHT_LB_PORT=$lb_port manager stack deploy --resolve-image never -c "$here/stack.yml" -c "$here/stack.tls.yml" \
    "$stack" >"$tmp/deploy.log" 2>&1 || { cat "$tmp/deploy.log" >&2; fail "docker stack deploy with TLS"; }
  converge 3 240 >/dev/null || fail "the TLS stack did not come up (its health checks speak TLS)"
  log "3 replicas healthy over TLS and up in HAProxy in $((SECONDS - t0)) s: $(replicas_by_node)"
  tls_args=(--tls-ca "$tmp/certs/ca.pem")
  fflight verify --server "$lb" --token-file "$tmp/token" "${tls_args[@]}" --jobs 10 --vertices 2000 >"$tmp/verify.txt" 2>&1 ||
    { cat "$tmp/verify.txt" >&2; fail "fflight verify over TLS through HAProxy"; }
  log "verify over TLS: $(grep -m1 PASS "$tmp/verify.txt")"
  if fflight health --server "$lb" --timeout 5 >"$tmp/plain.txt" 2>&1; then
    fail "a plaintext client got an answer through the TLS stack"
  fi
  log "a plaintext client is refused: $(tail -n 1 "$tmp/plain.txt" | cut -c1-120)"
  serial() { openssl x509 -noout -serial -in "$1" | cut -d= -f2; }
  served_serial() {
    in_node_net 1 openssl s_client -connect "$lb" -CAfile "$tmp/certs/ca.pem" </dev/null 2>/dev/null |
      openssl x509 -noout -serial | cut -d= -f2
  }
  [[ $(served_serial) == "$(serial "$tmp/certs/server.pem")" ]] || fail "the replicas do not serve the first certificate"
  update_step rotate completed 3 \
    --secret-rm fflight_cert --secret-add source=fflight_cert_2,target=fflight_cert,mode=0444 \
    --secret-rm fflight_key --secret-add source=fflight_key_2,target=fflight_key,uid=10001,gid=10001,mode=0400
  [[ $(served_serial) == "$(serial "$tmp/certs/server2.pem")" ]] || fail "the replicas do not serve the new certificate"
  log "  the replicas serve the new certificate (serial $(serial "$tmp/certs/server2.pem"))"
  manager stack rm "$stack" >/dev/null
fi
# The rest (leaving the swarm, the nodes, the namespaces, the state) is the cleanup's.
