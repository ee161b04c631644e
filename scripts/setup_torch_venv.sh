#!/usr/bin/env bash
# Creates a Python virtual environment with the newest PyTorch from PyPI, used only as a second
# CPU baseline by scripts/bench_unet.sh (the tests use Debian's python3-torch). Several GB.
# Usage: scripts/setup_torch_venv.sh [VENV_DIR]   (default: build/torch-venv). Idempotent.
set -euo pipefail
venv="${1:-$(dirname "$0")/../build/torch-venv}"
if [[ -x "$venv/bin/python" ]] && "$venv/bin/python" -c "import torch" 2>/dev/null; then
  echo "setup_torch_venv: $venv ready (torch $("$venv/bin/python" -c 'import torch; print(torch.__version__)'))"
  exit 0
fi
/usr/bin/python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check torch numpy
"$venv/bin/python" -c "import torch; print('setup_torch_venv: torch', torch.__version__)"
