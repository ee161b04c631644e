#!/usr/bin/env bash
# Fetches real photos from Debian packages (no network beyond the Debian mirror): apt-get
# download + dpkg -x of opencv-doc, python3-skimage and plasma-workspace-wallpapers into the
# gitignored data/debian/, then links the usable photos (jpg/png, >= 480 px) into data/photos/.
# Usage: scripts/fetch_photos.sh   (idempotent)
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p data/debian/debs data/photos
cd data/debian/debs
for pkg in opencv-doc python3-skimage plasma-workspace-wallpapers; do
  if ! ls "${pkg}"_*.deb >/dev/null 2>&1; then
    apt-get download "$pkg" || echo "fetch_photos: cannot download $pkg (run apt-get update?)" >&2
  fi
done
cd ..
for deb in debs/*.deb; do
  [[ -f "$deb" ]] || continue
  name=$(basename "$deb" .deb)
  [[ -d "x/$name" ]] || { mkdir -p "x/$name" && dpkg -x "$deb" "x/$name"; }
done
cd ../..
count=0
while IFS= read -r -d '' f; do
  dims=$(python3 - "$f" 2>/dev/null <<'PY' || true
import struct, sys
p = sys.argv[1]
b = open(p, 'rb').read(1 << 16)
w = h = 0
if b[:8] == b'\x89PNG\r\n\x1a\n':
    w, h = struct.unpack('>II', b[16:24])
elif b[:2] == b'\xff\xd8':
    i = 2
    while i < len(b) - 9:
        if b[i] != 0xff: i += 1; continue
        m = b[i + 1]
        if m in (0xc0, 0xc1, 0xc2):
            h, w = struct.unpack('>HH', b[i + 5:i + 9]); break
        i += 2 + struct.unpack('>H', b[i + 2:i + 4])[0]
print(w, h)
PY
)
  w=${dims% *}; h=${dims#* }
  if [[ -n "$w" && "$w" -ge 480 && "$h" -ge 480 ]]; then
    # Flatten the package path into a unique file name.
    link="data/photos/$(echo "${f#data/debian/x/}" | tr '/' '_')"
    [[ -e "$link" ]] || ln -s "$(realpath "$f")" "$link"
    count=$((count + 1))
  fi
done < <(find data/debian/x -type f \( -iname '*.jpg' -o -iname '*.jpeg' -o -iname '*.png' \) -size +40k -print0 | sort -z)
echo "fetch_photos: $count photos in data/photos/"
