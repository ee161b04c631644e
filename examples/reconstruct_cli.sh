#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A COLMAP reconstruction from NeSS-ST keypoints with the command lines only (examples/README.md):
# `ness extract` into a COLMAP database, `ness match` with geometric verification, then
# Debian's `colmap mapper` (COLMAP 3.8) and `colmap model_analyzer`.
# Usage: examples/reconstruct_cli.sh IMAGES_DIR WORK_DIR [NESS_BINARY]
set -euo pipefail
images=$1
work=$2
ness=${3:-ness}
mkdir -p "$work/sparse"
"$ness" extract --detector ness-st --num-keypoints 2048 --descriptor rootsift \
  --format colmap-db --output "$work/database.db" --root "$images" "$images"
"$ness" match --database "$work/database.db" --exhaustive --verify fundamental
colmap mapper --database_path "$work/database.db" --image_path "$images" \
  --output_path "$work/sparse"
colmap model_analyzer --path "$work/sparse/0"
