#!/usr/bin/env bash
# Render OUTDIR/scene.wrl in a real VRML97 browser (Debian's view3dscene, headless under
# xvfb-run) to a PNG, from the file's first Viewpoint.
# Usage: scripts/render_vrml.sh OUTDIR OUT.png
# Installs view3dscene, xvfb and xauth with apt-get when missing (as root).
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 OUTDIR OUT.png" >&2
  exit 2
fi
dir="$1"
out="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"
if [ ! -f "$dir/scene.wrl" ]; then
  echo "render_vrml: $dir/scene.wrl: no such file" >&2
  exit 2
fi
if ! command -v view3dscene >/dev/null 2>&1 || ! command -v xvfb-run >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "render_vrml: installing view3dscene, xvfb and xauth with apt-get" >&2
    apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq view3dscene xvfb xauth >&2
  else
    echo "render_vrml: view3dscene and xvfb-run are needed (apt-get install view3dscene xvfb)" >&2
    exit 2
  fi
fi
# view3dscene resolves the atlas URLs relative to the file: run it from the folder.
cd "$dir"
timeout 300 xvfb-run -a -s "-screen 0 1280x960x24" view3dscene scene.wrl --screenshot 0 "$out" >/dev/null 2>&1
if [ ! -s "$out" ]; then
  echo "render_vrml: view3dscene wrote no screenshot" >&2
  exit 1
fi
echo "$out"
