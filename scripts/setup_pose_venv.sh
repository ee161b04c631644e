#!/usr/bin/env bash
# Creates the Python virtual environment used only by the pose reference tests: pydegensac (the
# authors' fundamental-matrix estimator) and numpy, from PyPI. Never used by the library.
# Usage: scripts/setup_pose_venv.sh [VENV_DIR]   (default: build/pose-venv). Idempotent.
set -euo pipefail
venv="${1:-$(dirname "$0")/../build/pose-venv}"
if [[ -x "$venv/bin/python" ]] && "$venv/bin/python" -c "import pydegensac, numpy" 2>/dev/null; then
  echo "setup_pose_venv: $venv ready"
  exit 0
fi
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check numpy pydegensac
"$venv/bin/python" -c "import pydegensac, numpy; print('setup_pose_venv: pydegensac', pydegensac.__file__)"
