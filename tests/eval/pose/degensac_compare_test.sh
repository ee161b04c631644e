#!/usr/bin/env bash
# pydegensac beside our OpenCV USAC F path on the same dominant-plane matches. Creates
# the venv with scripts/setup_pose_venv.sh when needed; FAILS (never skips) when pydegensac
# cannot be installed. Usage: degensac_compare_test.sh TOOL SOURCE_DIR VENV_DIR WORK_DIR
set -euo pipefail
tool=$1 src=$2 venv=$3 work=$4
if ! "$src/scripts/setup_pose_venv.sh" "$venv"; then
  echo "FAIL: pydegensac could not be installed into $venv (PyPI reachable? see above)" >&2
  exit 1
fi
rm -rf "$work" && mkdir -p "$work"
"$tool" write "$work"
"$venv/bin/python" "$src/tests/eval/pose/pydegensac_reference.py" "$work" 1.0
"$tool" compare "$work"
