#!/usr/bin/env bash
# Installs those of the given Debian packages that are missing (apt-get
# update first, only when something is missing). Used by the scripts that
# need packages (setup.sh: scripts/packages.txt; sanitize.sh, fuzz.sh: more).
#   scripts/apt_install.sh [--with-project-packages] PACKAGE...
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)

packages=()
if [[ ${1:-} == --with-project-packages ]]; then
  shift
  mapfile -t packages < <(grep -v '^#' "$root/scripts/packages.txt" | grep -v '^$')
fi
packages+=("$@")
missing=()
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if ((${#missing[@]})); then
  echo "apt_install: installing ${missing[*]}" >&2
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
