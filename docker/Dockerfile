# fflightd and fflight on PoCL's CPU device.
#
#   docker build --network host -f docker/Dockerfile -t fflight .
#   docker run --rm --network host -e FFLIGHT_LISTEN=127.0.0.1:7878 fflight
#   docker run --rm --network host fflight fflight health --server 127.0.0.1:7878
#
# Configuration: fflightd's environment variables (FFLIGHT_LISTEN,
# FFLIGHT_MAX_QUEUE, ... : `docker run --rm fflight --help` lists them), or
# its options as the container's arguments. Any other command (fflight ...)
# runs as given. PoCL caches the kernels it builds in the volume at
# /var/cache/pocl: a container that finds them there is ready in a fraction
# of the first start's time.

# ---- runtime: the shared libraries fflightd and fflight link (ldd) and PoCL,
# without the binaries. It comes first, so that `--target runtime` builds
# nothing else (the legacy builder builds every stage before its target):
# docker/prebuilt.Dockerfile adds binaries built outside to it.
# The metadata comes first, on the small base: the legacy builder makes a
# container for every instruction, and a copy of the image for each with
# the vfs storage driver.
FROM debian:bookworm-slim AS runtime
RUN useradd --system --user-group --uid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin fflight \
 && install -d -o fflight -g fflight /var/cache/pocl /run/fflightd
# 0.0.0.0 so that a published port reaches it; with host networking set
# FFLIGHT_LISTEN to 127.0.0.1 and a port or a range (docker/compose.yml).
ENV FFLIGHT_LISTEN=0.0.0.0:7878 \
    POCL_CACHE_DIR=/var/cache/pocl \
    FFLIGHT_ADDRESS_FILE=/run/fflightd/address
VOLUME /var/cache/pocl
EXPOSE 7878
# The entrypoint records the port fflightd took (FFLIGHT_LISTEN may be a
# range); `fflight health` asks it, exit 0 when ready. The first start builds
# the kernels (tens of seconds on two cores); later ones find them cached.
# FFLIGHT_HEALTH_ARGS: the check's TLS options when fflightd serves TLS
# (docs/SECURITY.md, "TLS in docker"), e.g. --tls-ca /run/secrets/fflight_ca.
HEALTHCHECK --interval=2s --timeout=5s --start-period=180s --retries=3 \
  CMD fflight health --timeout 3 --server "$(cat "$FFLIGHT_ADDRESS_FILE")" ${FFLIGHT_HEALTH_ARGS:-} || exit 1
ENTRYPOINT ["fflightd-entrypoint"]

# PoCL brings clang and LLVM (it compiles the kernels at run time); what
# the image drops of them and of its base is what only a developer uses:
# sanitizer and profiling runtimes, static libraries, documentation, and
# translations.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      pocl-opencl-icd ocl-icd-libopencl1 libsimdjson14 libassimp5 libpng16-16 zlib1g libssl3 \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /var/log/apt /var/log/dpkg.log \
 && find /usr/lib/llvm-*/lib/clang -name 'libclang_rt.*' -delete \
 && rm -rf /usr/lib/llvm-*/lib/*.a /usr/lib/x86_64-linux-gnu/lib*san.so* \
      /usr/share/doc/* /usr/share/man/* /usr/share/info/* /usr/share/locale/*

# ---- build: the -dev packages of scripts/packages.txt, minus those of the tests and benchmarks
FROM debian:bookworm-slim AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config \
      ocl-icd-opencl-dev opencl-c-headers libglm-dev libboost1.81-dev nlohmann-json3-dev \
      libsimdjson-dev libassimp-dev libpng-dev zlib1g-dev libssl-dev \
 && rm -rf /var/lib/apt/lists/*
COPY . /src
# RelWithDebInfo's -O2 without its -g: the install strips the binaries, and
# -g makes GCC take half as long again (server/session.cpp: 19 s against 12 s).
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -DNDEBUG" \
      -DFFLIGHT_BUILD_TESTS=OFF -DFFLIGHT_BUILD_BENCH=OFF \
 && cmake --build /build -j "$(nproc)" --target fflightd fflight \
 && cmake --install /build --prefix /opt/fflight --strip \
 && install -m 755 /src/docker/entrypoint.sh /opt/fflight/bin/fflightd-entrypoint

# ---- the image: the runtime stage with the binaries built from source above.
FROM runtime
COPY --from=build /opt/fflight/bin/ /usr/local/bin/
USER fflight
