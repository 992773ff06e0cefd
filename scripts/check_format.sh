#!/usr/bin/env bash
# Checks that every C++, OpenCL C and header file of the tree is formatted as
# .clang-format says (Debian 12's clang-format 14). Fix with:
#   clang-format -i $(git ls-files '*.cpp' '*.hpp' '*.h' '*.cl')
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
"$root/scripts/apt_install.sh" clang-format
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.cl')
if ! clang-format --dry-run --Werror "${files[@]}"; then
  echo "check_format: the files above differ from .clang-format; run clang-format -i on them" >&2
  exit 1
fi
echo "check_format: ${#files[@]} files formatted as .clang-format says"
