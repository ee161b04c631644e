#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Throughput of `ness extract` (images per second) over the 50 photos listed in
# data_lists/photos/extract_photos.txt (Debian packages fetched by scripts/fetch_photos.sh into
# data/debian/root). Runs detection only and detection + SIFT, with 1 and 2 decoding threads,
# each `repeats` times, on the default device (or --device given after the repeats argument).
# The rate counts the pipeline only (decode, detect, describe, write), not the one-off kernel
# build. Usage: scripts/bench_extract.sh [repeats] [ness extract options...]
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-2}
shift || true
list=data_lists/photos/extract_photos.txt
root=data/debian/root
if ! [[ -f $root/usr/share/wallpapers/Autumn/contents/images/1920x1080.jpg ]]; then
  scripts/fetch_photos.sh
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target ness_cli >/dev/null
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "bench_extract: $(grep -vc '^#' $list) images from $list; $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg)"
for descriptor in none sift; do
  for threads in 1 2; do
    for ((r = 1; r <= repeats; r++)); do
      line=$(build/bin/ness extract --progress none --descriptor "$descriptor" --threads "$threads" \
        --root "$root" -o "$out/f.h5" "$@" "$list" 2>/dev/null)
      rate=$(sed -n 's/.*(\([0-9.]*\) images\/s).*/\1/p' <<<"$line")
      secs=$(sed -n 's/.* in \([0-9.]*\) s .*/\1/p' <<<"$line")
      echo "descriptor=$descriptor threads=$threads run=$r: $rate images/s ($secs s)"
    done
  done
done
echo "bench_extract: load after $(cut -d' ' -f1-3 /proc/loadavg)"
