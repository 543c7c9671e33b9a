#!/bin/sh
# Regenerates docs/images/studio-*.png with the studio's headless mode, and
# docs/images/web-*.png with the web console's end-to-end test:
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

# The web console's pictures: the end-to-end test's screenshots of each step
# (tests/web/e2e.mjs, headless Chromium against a real cairn serve).
web_out=$build/test-output/web/user-guide
node "$root/tests/web/e2e.mjs" --cairn "$build/bin/cairn" --library "$library" \
  --client-packages "$root/web/client" --out "$web_out"
for shot in "$web_out"/web-*.png; do
  cp "$shot" "$root/docs/images/$(basename "$shot")"
done
ls -l "$root"/docs/images/web-*.png
