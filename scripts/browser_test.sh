#!/usr/bin/env bash
# The report in a real browser: Debian's Chromium, headless, driven by puppeteer-core, opens a
# bake's report.html through `lumatlas view`, loads both scenes of its live view in X_ITE and
# compares each canvas with view3dscene's render of the same viewpoint (scripts/check_browser.py
# says how). Then the same on a copy whose first atlas's texture path is broken, which must fail
# the comparison.
# Usage: scripts/browser_test.sh LUMATLAS OUTDIR [SCREENSHOT.png]
#   LUMATLAS    the lumatlas binary
#   OUTDIR      a bake's folder with scene.wrl and a glTF scene
#   SCREENSHOT  where to copy the top of the report as Chromium showed it (the README's picture)
# Installs Chromium with apt-get (as root) and puppeteer-core into <repo>/.tools/browser.
set -euo pipefail
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: $0 LUMATLAS OUTDIR [SCREENSHOT.png]" >&2
  exit 2
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
lumatlas="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
outdir="$2"
screenshot="${3:-}"

. "$ROOT/scripts/install.sh"
browser_install browser_test || exit 2
python="$("$ROOT/scripts/python_env.sh")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# What Chromium shows of a bake's report.
see() {
  timeout 600 node "$ROOT/scripts/report_browser.mjs" "$lumatlas" "$1" "$2"
}
see "$outdir" "$work/good"
# The reference: view3dscene's render at the canvas's size.
size="$(node -e 'const s=require(process.argv[1]).scenes[0].size; process.stdout.write(s.join("x"))' \
  "$work/good/result.json")"
RENDER_VRML_GEOMETRY="$size" "$ROOT/scripts/render_vrml.sh" "$outdir" "$work/good/view3dscene.png" >/dev/null
"$python" "$ROOT/scripts/check_browser.py" "$outdir" "$work/good" "$work/good/view3dscene.png"
if [ -n "$screenshot" ]; then
  cp "$work/good/page.png" "$screenshot"
fi

# The self-test: the first atlas's path broken in both scenes, against the same reference.
broken="$work/broken_bake"
cp -r "$outdir" "$broken"
sed -i 's/"atlas_00\.png"/"missing_00.png"/' "$broken/scene.wrl" "$broken/scene.gltf"
if cmp -s "$outdir/scene.wrl" "$broken/scene.wrl" || cmp -s "$outdir/scene.gltf" "$broken/scene.gltf"; then
  echo "browser_test: the self-test found no atlas_00.png to break" >&2
  exit 1
fi
see "$broken" "$work/broken"
"$python" "$ROOT/scripts/check_browser.py" "$broken" "$work/broken" "$work/good/view3dscene.png" \
  --expect-mismatch
