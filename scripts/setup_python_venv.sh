#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Creates the Python virtual environment of the `ness` Python package (docs/python.md) and
# installs the package into it: the build tools (scikit-build-core, nanobind) and the test tools
# (pytest, numpy) from PyPI, then `pip install .` of this repository, which builds the nanobind
# module and libness with CMake in build-python/ (persistent, through ccache when present: the top
# CMakeLists.txt sets it for scikit-build-core builds, so a
# rebuild only compiles what changed). The C++ library's own dependencies stay Debian's.
# Usage: scripts/setup_python_venv.sh [VENV_DIR]   (default: build/python-venv). Idempotent: the
# tools are installed once, `pip install .` runs every time (a no-op build when nothing changed).
# Warnings are errors here (NESS_WERROR=ON), as in scripts/run_tests.sh's build.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${1:-$root/build/python-venv}"
tools='import numpy, pytest, nanobind, scikit_build_core, pycolmap; print(f"numpy {numpy.__version__}, nanobind {nanobind.__version__}, pycolmap {pycolmap.__version__}")'
pip=("$venv/bin/python" -m pip --disable-pip-version-check)
if ! [[ -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c "$tools" >/dev/null 2>&1; then
  /usr/bin/python3 -m venv "$venv"
  # pycolmap: examples/reconstruct.py, run by tests/examples/examples_test.py.
  "${pip[@]}" install --quiet scikit-build-core nanobind pytest numpy pycolmap
fi
# ccache: relative paths under the repository's parent, build/'s generator (pyproject.toml:
# Makefiles compile in each target's folder) and compiler (not Python's x86_64-linux-gnu-g++),
# so that build-python/ and build/ share their cache entries: a fresh scripts/run_tests.sh
# compiles libness once.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}"
export CC="${CC:-cc}" CXX="${CXX:-c++}"
# --no-build-isolation: the build tools of the venv (no download per install).
"${pip[@]}" install --quiet --no-build-isolation \
  --config-settings=cmake.define.NESS_WERROR=ON "$root"
echo "setup_python_venv: $venv ready ($("$venv/bin/python" -c "$tools"); $("$venv/bin/python" -c 'import ness; print("ness", ness.__version__)'))"
