#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every detector on the project's own benchmarks (homography, pose, sfm), one result JSON each,
# then `ness report`. Makes the benchmarks first when they are missing (photos from
# scripts/fetch_photos.sh). Settings shared by every detector: k = 2048, RootSIFT at 12 px,
# homography ratio 0.95 and RANSAC 3 px, pose ratio 0.95 (fundamental, USAC), COLMAP defaults.
# Usage: scripts/eval_detectors.sh [--ness BIN] [--out DIR] [--only homography|pose|sfm]
#        [--detectors "shi-tomasi log ..."] [--tag NAME] [-- EXTRA...]
# EXTRA arguments go to every eval command (for example -- --model runs/x/final.safetensors);
# --tag NAME names the result files <protocol>_<detector>_<NAME>.json.
set -euo pipefail
cd "$(dirname "$0")/.."
ness=build/bin/ness
out=out/eval
only=""
detectors="shi-tomasi harris doh log ss-st rs-st ness-st sift akaze orb cv-shi-tomasi"
tag=""
extra=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --ness) ness=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --detectors) detectors=$2; shift 2 ;;
    --tag) tag=_$2; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    *) echo "eval_detectors.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
bench=data/benchmarks
mkdir -p "$out"
if [[ ! -d $bench/hp-test || ! -d $bench/pose-test || ! -d $bench/sfm-test ]]; then
  [[ -d data/photos ]] || scripts/fetch_photos.sh
  [[ -d $bench/hp-test ]] ||
    "$ness" make-benchmark homography --photos data/photos --seed 1 --kinds both --output $bench/hp-test
  [[ -d $bench/pose-test ]] ||
    "$ness" make-benchmark pose --photos data/photos --num-pairs 60 --seed 1 --output $bench/pose-test
  [[ -d $bench/sfm-test ]] ||
    "$ness" make-benchmark sfm --photos data/photos --seed 1 --output $bench/sfm-test
fi
for d in $detectors; do
  if [[ -z $only || $only == homography ]]; then
    "$ness" eval homography --root $bench/hp-test --detector "$d" --ratio 0.95 --threshold 3 \
      --quiet --output "$out/homography_$d$tag.json" "${extra[@]}" | tail -n 1
  fi
  if [[ -z $only || $only == pose ]]; then
    "$ness" eval pose --pairs $bench/pose-test/pairs.txt --detector "$d" --ratio 0.95 --quiet \
      --output "$out/pose_$d$tag.json" "${extra[@]}" | tail -n 1
  fi
  if [[ -z $only || $only == sfm ]]; then
    "$ness" eval sfm --root $bench/sfm-test --detector "$d" --quiet --output "$out/sfm_$d$tag.json" \
      "${extra[@]}" | tail -n 1
  fi
done
if [[ -z $tag && ( -z $only || $only == sfm ) ]]; then
  "$ness" eval sfm --root $bench/sfm-test --detector colmap-sift --quiet \
    --output "$out/sfm_colmap-sift.json" | tail -n 1
fi
"$ness" report "$out"/*.json --output "$out/report.html"
echo "report: $out/report.html, $out/report.md"
