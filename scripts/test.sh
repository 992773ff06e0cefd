#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs the tests.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/setup.sh"
cd "$root/build"
ctest -j "$(nproc)" --output-on-failure --timeout 900
