#!/bin/sh
# Regenerates docs/images/studio-*.png with the studio's headless mode:
#   tests/studio/scripts/make_user_guide_images.sh BUILD_DIR [LIBRARY]
# LIBRARY defaults to assets/stones/default. Screenshots keep 5 bits per
# channel (the script says so) to stay under 300 KB each.
set -eu
build=$(cd "${1:?usage: $0 BUILD_DIR [LIBRARY]}" && pwd)
root=$(cd "$(dirname "$0")/../../.." && pwd)
# Run from the checkout with a relative library path, so the pictures show
# "assets/stones/default" rather than wherever this checkout happens to live.
cd "$root"
library=${2:-assets/stones/default}
out=$build/test-output/studio/user-guide
rm -rf "$out" && mkdir -p "$out"
sed "s#@LIBRARY@#$library#" "$root/tests/studio/scripts/user_guide.txt" > "$out/script.txt"
"$build/bin/cairn-studio" --headless --width 1280 --height 720 --script "$out/script.txt" --out "$out"
for shot in "$out"/[0-9]*.png; do
  cp "$shot" "$root/docs/images/studio-$(basename "$shot")"
done
ls -l "$root"/docs/images/studio-*.png
