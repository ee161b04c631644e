#!/usr/bin/env bash
# The README's main command: installs missing dependencies, builds ness in Release and runs the
# main job on the bundled image data/images/building.jpg.
# Until the detector lands this runs the device self-check (builds every kernel, checks one).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target ness_cli
build/bin/ness devices
build/bin/ness selfcheck "$@"
