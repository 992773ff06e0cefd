# TLS end to end for docker/stack.yml (docs/SECURITY.md, "TLS in docker"):
# the replicas serve their job port over TLS, HAProxy passes the sessions
# through (TCP mode) and health-checks the replicas over TLS against the CA.
#
#   docker secret create fflight_cert server.pem      # names the address clients dial (the balancer's)
#   docker secret create fflight_key server.key
#   docker secret create fflight_ca ca.pem
#   FFLIGHT_TLS_SERVER_NAME=NAME \
#     docker stack deploy --resolve-image never -c docker/stack.yml -c docker/stack.tls.yml fflight
#   fflight bench --server NODE:7800 --token-file token.txt --tls-ca ca.pem
#
# New certificates: new secrets (`docker secret create fflight_cert_2 ...`)
# and `docker service update --secret-rm fflight_cert --secret-add
# source=fflight_cert_2,target=fflight_cert ...`, which rolls the replicas
# one at a time (start-first: no job lost). Mutual TLS: add
# FFLIGHT_TLS_CLIENT_CA with its secret, and a client certificate to
# FFLIGHT_HEALTH_ARGS.
version: "3.8"

services:
  fflightd:
    environment:
      FFLIGHT_TLS_CERT: /run/secrets/fflight_cert
      FFLIGHT_TLS_KEY: /run/secrets/fflight_key
      # The image's HEALTHCHECK (fflight health) over TLS too. It dials the
      # address fflightd listens on, 0.0.0.0, which no certificate names:
      # it checks the name the certificate carries instead (the balancer's,
      # FFLIGHT_TLS_SERVER_NAME; scripts/make_test_certs.sh's is localhost).
      FFLIGHT_HEALTH_ARGS: --tls-ca /run/secrets/fflight_ca --tls-server-name ${FFLIGHT_TLS_SERVER_NAME:-localhost}
    secrets:
      - source: fflight_cert
        mode: 0444
      # fflightd refuses a key its group or others can read.
      - source: fflight_key
        uid: "10001"
        gid: "10001"
        mode: 0400
      - source: fflight_ca
        mode: 0444

  haproxy:
    environment:
      FFLIGHT_BACKEND_TLS_CA: /run/secrets/fflight_ca
    secrets:
      - source: fflight_ca
        mode: 0444

secrets:
  fflight_cert:
    external: true
  fflight_key:
    external: true
  fflight_ca:
    external: true
