#!/usr/bin/env bash
# Render OUTDIR/scene.wrl (or another .wrl inside OUTDIR) in a real VRML97 browser (Debian's
# view3dscene, headless under xvfb-run) to a PNG, from the file's first Viewpoint.
# Usage: scripts/render_vrml.sh OUTDIR OUT.png [WRL]
#   WRL: a .wrl file inside OUTDIR, relative to it (default scene.wrl); its URLs resolve
#        relative to its own folder, e.g. crosscheck/view_0.wrl with Inline { url "../scene.wrl" }.
# Environment (optional):
#   RENDER_VRML_GEOMETRY=WxH   image size (view3dscene --geometry; default: its own window size)
#   RENDER_VRML_TRANSPARENT=1  transparent background (RGBA PNG, alpha 0 where nothing is drawn)
# Installs view3dscene, xvfb and xauth with apt-get when missing (as root).
set -euo pipefail
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: $0 OUTDIR OUT.png [WRL]" >&2
  exit 2
fi
dir="$1"
out="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"
wrl="${3:-scene.wrl}"
case "/$wrl/" in
  //* | */../*)
    echo "render_vrml: $wrl: must be a relative path inside $dir" >&2
    exit 2
    ;;
esac
if [ ! -f "$dir/$wrl" ]; then
  echo "render_vrml: $dir/$wrl: no such file" >&2
  exit 2
fi
options=()
screen="1280x960"
if [ -n "${RENDER_VRML_GEOMETRY:-}" ]; then
  if ! [[ "$RENDER_VRML_GEOMETRY" =~ ^([0-9]+)x([0-9]+)$ ]]; then
    echo "render_vrml: RENDER_VRML_GEOMETRY=$RENDER_VRML_GEOMETRY: expected WxH" >&2
    exit 2
  fi
  options+=(--geometry "$RENDER_VRML_GEOMETRY")
  # The virtual screen must hold the window.
  sw=$((BASH_REMATCH[1] > 1280 ? BASH_REMATCH[1] : 1280))
  sh=$((BASH_REMATCH[2] > 960 ? BASH_REMATCH[2] : 960))
  screen="${sw}x${sh}"
fi
if [ "${RENDER_VRML_TRANSPARENT:-0}" = 1 ]; then
  options+=(--screenshot-transparent)
fi
. "$(dirname "${BASH_SOURCE[0]}")/install.sh"
if ! command -v view3dscene >/dev/null 2>&1 || ! command -v xvfb-run >/dev/null 2>&1; then
  if ! apt_install render_vrml view3dscene xvfb xauth; then
    echo "render_vrml: view3dscene and xvfb-run are needed (apt-get install view3dscene xvfb)" >&2
    exit 2
  fi
fi
# view3dscene resolves URLs relative to the file: run it from the file's folder.
cd "$dir/$(dirname "$wrl")"
rm -f "$out"
timeout 300 xvfb-run -a -s "-screen 0 ${screen}x24" \
  view3dscene "$(basename "$wrl")" ${options[@]+"${options[@]}"} --screenshot 0 "$out" >/dev/null 2>&1
if [ ! -s "$out" ]; then
  echo "render_vrml: view3dscene wrote no screenshot" >&2
  exit 1
fi
echo "$out"
