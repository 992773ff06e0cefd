# fflight on Docker Swarm: fflightd replicas spread over the nodes, HAProxy in
# front finding them through Docker's DNS.
#
#   docker swarm init --advertise-addr ADDR            # then `docker swarm join` on the others
#   docker secret create fflight_token token.txt       # 16 to 1024 characters
#   docker stack deploy --resolve-image never -c docker/stack.yml fflight
#   fflight bench --server NODE:7800 --token-file token.txt
#   docker service scale fflight_fflightd=5
#   docker service update --image fflight:NEW fflight_fflightd   # rolling, start-first, rolls back on failure
#   docker stack rm fflight
#
# The images (fflight, fflight-haproxy) are docker/test.sh's or `docker
# compose -f docker/compose.yml build`'s; without a registry, each node needs
# them loaded (`docker save fflight | ssh NODE docker load`).
#
# No virtual IP and no ingress here (the engines this was made on have no
# IPVS): fflightd's service is endpoint_mode dnsrr, so `tasks.fflightd`
# resolves to every running replica, and HAProxy re-resolves it every second
# (docker/haproxy/entrypoint.sh, FFLIGHT_BACKENDS_DNS), follows scaling and
# replaced tasks, and health-checks each with a protocol `health` request.
# HAProxy's port is published in host mode on the node it runs on.
version: "3.8"

services:
  fflightd:
    image: ${FFLIGHT_IMAGE:-fflight:latest}
    init: true
    environment:
      FFLIGHT_LISTEN: 0.0.0.0:7878
      FFLIGHT_TOKEN_FILE: /run/secrets/fflight_token
      # The drain: answer what was accepted within 20 s of SIGTERM (the
      # stop_grace_period covers it); a start-first update has the new
      # replica healthy before the old one drains.
      FFLIGHT_GRACE_PERIOD: 20s
    secrets:
      - source: fflight_token
        uid: "10001"
        gid: "10001"
        mode: 0400
    networks:
      - fflight
    volumes:
      - pocl-cache:/var/cache/pocl
    stop_grace_period: 30s
    deploy:
      mode: replicated
      replicas: 3
      endpoint_mode: dnsrr
      placement:
        max_replicas_per_node: 2
        preferences:
          - spread: node.id
      update_config:
        parallelism: 1
        delay: 2s
        order: start-first
        failure_action: rollback
        monitor: 20s
        max_failure_ratio: 0
      rollback_config:
        parallelism: 1
        order: start-first
        failure_action: pause
        monitor: 10s
      restart_policy:
        condition: any
        delay: 2s
        window: 30s
      resources:
        reservations:
          cpus: "0.5"
          memory: 512M
        limits:
          cpus: "2"
          memory: 6G

  haproxy:
    image: ${FFLIGHT_HAPROXY_IMAGE:-fflight-haproxy:latest}
    environment:
      FFLIGHT_LB_LISTEN: 0.0.0.0:7800
      FFLIGHT_BACKENDS_DNS: tasks.fflightd:7878
      FFLIGHT_MAX_REPLICAS: "16"
    networks:
      - fflight
    # The image's check wants one replica up behind it: the replicas' first
    # start builds the kernels (tens of seconds), so give it as long.
    healthcheck:
      start_period: 180s
    ports:
      - target: 7800
        published: ${FFLIGHT_LB_PORT:-7800}
        protocol: tcp
        mode: host
    deploy:
      replicas: 1
      endpoint_mode: dnsrr
      # On a manager: the address clients use stays put when a worker
      # node goes away.
      placement:
        constraints:
          - node.role == manager
      update_config:
        order: stop-first
        failure_action: rollback
      restart_policy:
        condition: any
        delay: 1s

networks:
  fflight:
    driver: overlay
    attachable: true

volumes:
  pocl-cache:

secrets:
  fflight_token:
    external: true
