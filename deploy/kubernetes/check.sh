#!/usr/bin/env bash
# What can be checked of deploy/kubernetes/ without a cluster: kustomize
# renders it (kubectl's, Debian's kubernetes-client when there is none), the
# objects agree with each other, and fflightd run as the Deployment's
# container says (its environment, its token file's mode, on 127.0.0.1
# ports) answers the startup, liveness and readiness probes, takes a job
# with the token, and drains within terminationGracePeriodSeconds.
#   deploy/kubernetes/check.sh FFLIGHTD FFLIGHT
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
(($# == 2)) || { echo "usage: deploy/kubernetes/check.sh FFLIGHTD FFLIGHT" >&2; exit 2; }
command -v kubectl >/dev/null 2>&1 || { echo "check: no kubectl (scripts/setup.sh installs kubernetes-client)" >&2; exit 1; }
rendered=$(mktemp)
trap 'rm -f "$rendered"' EXIT
kubectl kustomize "$here" >"$rendered"
echo "check: kubectl kustomize rendered $(grep -c '^kind:' "$rendered") objects" >&2
python3 "$here/check_manifests.py" "$rendered" "$1" "$2"
