# HAProxy (Debian's package) in front of fflightd replicas: TCP mode,
# least-connections balancing, health checks that speak fflight's protocol.
#
#   docker build --network host -t fflight-haproxy docker/haproxy
#
# FFLIGHT_LB_LISTEN: where clients connect (default 127.0.0.1:7800).
# FFLIGHT_BACKENDS: the replicas, HOST:FIRST-LAST (default 127.0.0.1:7801-7816);
# every port of the range is a server, and those that fail the health check
# (no replica there, or a dead one) get no connections.
FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends haproxy socat \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /var/log/apt /var/log/dpkg.log \
      /usr/share/doc/* /usr/share/man/* /usr/share/info/* /usr/share/locale/* \
 && install -d -o haproxy -g haproxy /run/haproxy
COPY haproxy.cfg /etc/haproxy/fflight.cfg
COPY entrypoint.sh /usr/local/bin/haproxy-entrypoint
ENV FFLIGHT_LB_LISTEN=127.0.0.1:7800 \
    FFLIGHT_BACKENDS=127.0.0.1:7801-7816
USER haproxy
EXPOSE 7800
# Healthy while at least one replica is up behind it.
HEALTHCHECK --interval=2s --timeout=3s --start-period=10s --retries=2 \
  CMD echo "show stat" | socat -t 2 - UNIX-CONNECT:/run/haproxy/admin.sock | grep -q '^fflightd,BACKEND,.*,UP,'
ENTRYPOINT ["haproxy-entrypoint"]
