# TLS end to end for docker/compose.yml (docs/SECURITY.md, "TLS in docker"):
# every replica serves its job port over TLS with the certificate and key
# below, mounted as Docker secrets under /run/secrets; HAProxy stays in TCP
# mode and passes the sessions through (the TLS session is between the
# client and a replica), and its health check speaks TLS, verifying the
# replicas' certificates against the CA.
#
#   scripts/make_test_certs.sh docker/certs          # a test CA and certificates (or your CA's)
#   chown 10001 docker/certs/server.key              # the image's user `fflight` must own its key
#   FFLIGHT_CERTS=$PWD/docker/certs docker compose -f docker/compose.yml -f docker/compose.tls.yml up -d
#   fflight health --server 127.0.0.1:7800 --tls-ca docker/certs/ca.pem
#
# The certificate must name the address clients use, that is the balancer's
# (make_test_certs.sh's names localhost and 127.0.0.1). Compose outside a
# swarm mounts file secrets as they are on the host, owner and mode
# included: fflightd refuses a key its group or others can read, so the key
# is owned by uid 10001 with mode 0600 or 0400. Certificates and the CA may
# be world-readable. New certificates: replace the files, then
# `docker kill -s HUP` each replica (new connections get them; open ones
# keep theirs). For mutual TLS add FFLIGHT_TLS_CLIENT_CA (and a client
# certificate to FFLIGHT_HEALTH_ARGS and to HAProxy's check).
version: "3.8"

services:
  fflightd:
    environment:
      FFLIGHT_TLS_CERT: /run/secrets/fflight_cert
      FFLIGHT_TLS_KEY: /run/secrets/fflight_key
      # The image's HEALTHCHECK (fflight health) over TLS too.
      FFLIGHT_HEALTH_ARGS: --tls-ca /run/secrets/fflight_ca
    secrets:
      - fflight_cert
      - fflight_key
      - fflight_ca

  haproxy:
    environment:
      # docker/haproxy/entrypoint.sh: the health checks over TLS, the
      # replicas' certificates verified against this CA.
      FFLIGHT_BACKEND_TLS_CA: /run/secrets/fflight_ca
    secrets:
      - fflight_ca

secrets:
  fflight_cert:
    file: ${FFLIGHT_CERTS:-./certs}/server.pem
  fflight_key:
    file: ${FFLIGHT_CERTS:-./certs}/server.key
  fflight_ca:
    file: ${FFLIGHT_CERTS:-./certs}/ca.pem
