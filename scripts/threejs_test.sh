#!/usr/bin/env bash
# The lightmap mode as three.js shows it: bakes INPUT unlit and with --gltf-mode lightmap,
# renders both in headless Chromium through three.js and our MOZ_lightmap plugin
# (scripts/threejs_lightmap.mjs) and compares them (scripts/check_three.py says how). Then the
# same with the 8-bit linear lightmap alone (--lightmap-encoding linear), which must fail the
# banding measure.
# Usage: scripts/threejs_test.sh LUMATLAS INPUT
# Installs Chromium with apt-get (as root), puppeteer-core into <repo>/.tools/browser and three
# into <repo>/.tools/three.
set -euo pipefail
# THREE_VERSION=0.185.0 measures another release (README, "Lightmap convention").
THREE_VERSION="${THREE_VERSION:-0.187.0}"
if [ $# -ne 2 ]; then
  echo "usage: $0 LUMATLAS INPUT" >&2
  exit 2
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
lumatlas="$1"
input="$2"

. "$ROOT/scripts/install.sh"
browser_install threejs_test || exit 2
npm_install threejs_test "$ROOT/.tools/three" three "$THREE_VERSION" || exit 2
python="$("$ROOT/scripts/python_env.sh")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Renders two bakes (unlit, lightmap) into $3 and judges them with check_three.py's $4...
see() {
  THREE_PREFIX="$ROOT/.tools/three" timeout 600 node "$ROOT/scripts/threejs_lightmap.mjs" "$1" "$2" "$3"
  shift 3
  "$python" "$ROOT/scripts/check_three.py" "$@"
}
"$lumatlas" bake -q "$input" -o "$work/unlit"
"$lumatlas" bake -q "$input" -o "$work/lightmap" --gltf-mode lightmap
see "$work/unlit" "$work/lightmap" "$work/renders" "$work/renders"
# The self-test: today's 8-bit linear lightmap bands on the dim walls.
"$lumatlas" bake -q "$input" -o "$work/linear" --gltf-mode lightmap --lightmap-encoding linear
see "$work/unlit" "$work/linear" "$work/renders_linear" "$work/renders_linear" --expect-banding
