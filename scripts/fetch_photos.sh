#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Fetches the photos used by `ness make-benchmark` and the graf1 -> graf3 test case from Debian
# packages (apt-get download + dpkg -x, no root needed for the extraction) into the gitignored
# data/debian/, then copies the photos listed in data_lists/photos/benchmark_photos.txt into
# data/photos/. Packages: opencv-doc (examples/data: graf1/graf3, H1to3p), python3-skimage
# (skimage/data), plasma-workspace-wallpapers (KDE wallpapers, photographic ones); for training
# only: mate-backgrounds (nature photos), gnome-backgrounds (rendered 3D scenes).
# Also checks the training/validation photos of data_lists/training/ (used in place).
# Usage: scripts/fetch_photos.sh [--opencv-doc-only]
set -euo pipefail
cd "$(dirname "$0")/.."
root=data/debian
mkdir -p "$root/deb" "$root/root" data/photos
packages=(opencv-doc python3-skimage plasma-workspace-wallpapers mate-backgrounds gnome-backgrounds)
[[ "${1:-}" == "--opencv-doc-only" ]] && packages=(opencv-doc)
for pkg in "${packages[@]}"; do
  if ! ls "$root/deb/${pkg}"_*.deb >/dev/null 2>&1; then
    (cd "$root/deb" && apt-get download "$pkg")
  fi
  dpkg -x "$(ls "$root/deb/${pkg}"_*.deb | head -n 1)" "$root/root"
done
data="$root/root/usr/share/doc/opencv-doc/examples/data"
for f in graf1.png graf3.png H1to3p.xml; do
  [[ -f "$data/$f" ]] || { echo "fetch_photos.sh: $data/$f missing after extraction" >&2; exit 1; }
done
echo "graf1/graf3 test data: $data"
[[ "${1:-}" == "--opencv-doc-only" ]] && exit 0
n=0
while read -r rel name; do
  [[ -z "$rel" || "$rel" == \#* ]] && continue
  src="$root/root/$rel"
  [[ -f "$src" ]] || { echo "fetch_photos.sh: $src (listed in data_lists/photos/benchmark_photos.txt) missing" >&2; exit 1; }
  cp "$src" "data/photos/$name"
  n=$((n + 1))
done < data_lists/photos/benchmark_photos.txt
echo "copied $n photos into data/photos/"
# Training / validation photos of `ness train` (data_lists/training/*.txt): used in place from
# the extraction root (--data-root data/debian/root); only checked here.
for list in data_lists/training/train.txt data_lists/training/val.txt; do
  m=0
  while read -r rel; do
    [[ -z "$rel" || "$rel" == \#* ]] && continue
    [[ -f "$root/root/$rel" ]] || { echo "fetch_photos.sh: $root/root/$rel (listed in $list) missing" >&2; exit 1; }
    m=$((m + 1))
  done < "$list"
  echo "$list: $m photos present under $root/root"
done
