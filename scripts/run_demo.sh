#!/usr/bin/env bash
# The README's main command: installs missing dependencies, builds ness in Release and runs the
# main job on the bundled image data/images/building.jpg: `ness extract` (NeSS-ST keypoints with
# the bundled model models/ness-st.safetensors, SIFT descriptors) writing out/demo/keypoints.h5
# (hloc layout) and out/demo/draw/building.png, then prints a short summary.
# Extra arguments go to `ness extract` (for example --device 1, --detector harris).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target ness_cli
mkdir -p out/demo
summary=$(build/bin/ness extract --detector ness-st --model models/ness-st.safetensors \
  --num-keypoints 2048 --descriptor sift --output out/demo/keypoints.h5 --draw out/demo/draw \
  "$@" data/images/building.jpg)
echo "$summary"
keypoints=$(sed -n 's/^extracted [0-9]* of [0-9]* images (\([0-9]*\) keypoints.*/\1/p' <<<"$summary")
echo
echo "demo: ${keypoints:-?} NeSS-ST keypoints (model models/ness-st.safetensors, + SIFT descriptors) on data/images/building.jpg"
echo "demo: features  out/demo/keypoints.h5   (hloc layout: group 'building.jpg')"
echo "demo: drawing   out/demo/draw/building.png"
