#!/usr/bin/env bash
# Real photographs for the face-detection tests, from Debian packages (not installed:
# the .deb files are downloaded with apt-get and only their sample images extracted):
#   opencv-doc      examples/data/*.jpg|png  (messi5.jpg and ~90 others: faces and non-faces)
#   python3-skimage skimage/data/*.png|jpg   (astronaut.png, camera.png, ...)
#   python-matplotlib-data  sample_data/grace_hopper.jpg
# Output: build/test-images/ (cached; delete it to fetch again).
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/test-images
[ -f "$out/.complete" ] && exit 0
cache=build/deb-cache
mkdir -p "$cache" "$out"
( cd "$cache" && for p in opencv-doc python3-skimage python-matplotlib-data; do ls ${p}_*.deb >/dev/null 2>&1 || apt-get download "$p"; done )
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for deb in "$cache"/*.deb; do dpkg-deb -x "$deb" "$tmp"; done
find "$tmp/usr/share/doc/opencv-doc/examples/data" "$tmp/usr/lib/python3/dist-packages/skimage/data" \
  -maxdepth 1 -type f \( -name '*.jpg' -o -name '*.png' \) -exec cp {} "$out"/ \;
cp "$tmp/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg" "$out"/
touch "$out/.complete"
echo "test images: $(ls "$out" | wc -l) files in $out"
