# fflightd replicas behind HAProxy, on the host's network.
#
#   docker compose -f docker/compose.yml up -d --build        # (or docker-compose)
#   FFLIGHT_REPLICAS=5 docker compose -f docker/compose.yml up -d
#   docker compose -f docker/compose.yml up -d --scale fflightd=5
#   fflight bench --server 127.0.0.1:7800                     # clients talk to the balancer
#
# Every replica is the same container: each takes the first free port of
# FFLIGHT_PORTS on 127.0.0.1 (at most 16 by default), and HAProxy lists every
# port of that range, health-checks them all with a protocol `health`
# request, and balances connections (least connections) over those that
# answer ready. One port is published: HAProxy's, FFLIGHT_LB_PORT.
#
# Host networking because the local engine (../shared/docker/local-engine.sh)
# has no bridge network; it also keeps the balancer's hop off NAT.
version: "3.8"

services:
  fflightd:
    image: fflight:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
      network: host
    network_mode: host
    init: true
    restart: unless-stopped
    deploy:
      replicas: ${FFLIGHT_REPLICAS:-3}
    environment:
      FFLIGHT_LISTEN: 127.0.0.1:${FFLIGHT_PORTS:-7801-7816}
      FFLIGHT_GRACE_PERIOD: ${FFLIGHT_GRACE_PERIOD:-10}
    volumes:
      - pocl-cache:/var/cache/pocl
    stop_grace_period: 15s

  haproxy:
    image: fflight-haproxy:latest
    build:
      context: haproxy
      network: host
    network_mode: host
    restart: unless-stopped
    environment:
      FFLIGHT_LB_LISTEN: 127.0.0.1:${FFLIGHT_LB_PORT:-7800}
      FFLIGHT_BACKENDS: 127.0.0.1:${FFLIGHT_PORTS:-7801-7816}

# PoCL's kernel cache, shared by the replicas: a restarted or added replica
# finds the kernels built.
volumes:
  pocl-cache:
