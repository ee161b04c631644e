#!/usr/bin/env bash
# Formats every C++ and OpenCL source with .clang-format; --check only reports (exit 1 on diff).
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files --cached --others --exclude-standard -- \
  '*.cpp' '*.hpp' '*.cl' '*.clh' | while read -r f; do [[ -f "$f" ]] && echo "$f"; done)
fmt=$(command -v clang-format-14 || command -v clang-format)
if [[ "${1:-}" == "--check" ]]; then
  "$fmt" --dry-run --Werror "${files[@]}"
else
  "$fmt" -i "${files[@]}"
fi
