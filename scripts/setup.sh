#!/usr/bin/env bash
# Installs what fflight needs on Debian 12 (scripts/packages.txt) and
# configures and builds it into build/. Idempotent.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"

"$root/scripts/apt_install.sh" --with-project-packages
# deploy/kubernetes/check.sh (a test) renders the manifests with kubectl's
# kustomize: Debian's kubernetes-client unless a kubectl is already there.
command -v kubectl >/dev/null 2>&1 || "$root/scripts/apt_install.sh" kubernetes-client
# RelWithDebInfo with line tables only (-g1, not -g): profiles and stack
# traces keep their files and lines, and GCC compiles the tree in about a
# fifth less time (server/session.cpp: 24 s against 31 s).
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" >/dev/null
cmake --build "$root/build" -j "$(nproc)"
