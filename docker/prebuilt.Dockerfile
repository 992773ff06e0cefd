# The fflight image from binaries built outside Docker: docker/Dockerfile's
# runtime stage (tagged fflight-runtime:latest) with fflightd, fflight and
# the entrypoint of a build tree on a Debian 12 machine, the same Debian
# packages the runtime stage installs. docker/test.sh builds it when
# FFLIGHT_DOCKER_BUILD_TREE names a build tree (.ci/run: the tree its test
# suite just ran), so CI compiles fflightd once, not once more in the
# image. The image users build is docker/Dockerfile's, from source.
#
#   docker build --network host --target runtime -t fflight-runtime -f docker/Dockerfile .
#   cmake --install build --prefix CTX --strip && install docker/entrypoint.sh CTX/bin/fflightd-entrypoint
#   docker build --network host -t fflight -f docker/prebuilt.Dockerfile CTX
FROM fflight-runtime:latest
COPY bin/fflightd bin/fflight bin/fflightd-entrypoint /usr/local/bin/
USER fflight
