#!/usr/bin/env bash
# Mipmap bleeding (issue 23) in a bake's VRML as view3dscene shows it, from the file's first
# Viewpoint at 1280x960 and 320x240. VRML browsers build mipmaps of the atlases; where a lookup
# reads a coarse level, its texels average a chart's edge with the gutter and the next chart, and
# a too-narrow gutter shows as a thin line along the chart's edge (the wall under the ceiling in
# the README's picture). scripts/mip_bleed.py writes a reference of the same scene in which every
# chart has a texture of its own (its texels as in the atlas, everything else its own edge
# extended) at the same texel offsets, so the browser's mip levels, blur and aliasing are the same
# and only what other charts bring in differs; and a scene of texel coordinates, from whose render
# it gets the mip level looked up under every pixel. A pixel bleeds where the render and the
# reference differ by more than 6 levels; the bake bleeds when more than 20 pixels do at lookups
# up to mip level L (--max-level, default 4; "all" for every level), at either size.
# Usage: scripts/mip_bleed.sh OUTDIR [--browser view3dscene|x_ite] [--expect-bleeding]
#                              [--max-level L|all] [--size WxH] [--keep DIR]
#   OUTDIR            a bake's folder with scene.wrl and its atlases
#   --browser B       the VRML browser that renders: view3dscene (default; scripts/render_vrml.sh)
#                     or X_ITE in headless Chromium (scripts/x_ite_render.mjs, the copy the
#                     report's live view uses)
#   --expect-bleeding exit 0 only when bleeding is found (the test that the detector can fail)
#   --max-level L     count bleeding at lookups of mip level <= L only (default 4: a pixel that
#                     spans fewer than 16 texels); "all": at any level
#   --size WxH        render at this size only (default both); a self-test needs one size
#   --keep DIR        keep the renders, the references and the diagnostic pictures in DIR
#                     (diagnostic_WxH.png: the render, counted bleeding pixels red, others orange)
# Exit 0 when no bleeding is found (or, with --expect-bleeding, when it is), 1 otherwise, 2 on
# errors. Takes 30-40 s on the room (the reference's textures 15-20 s, six renders of 1-3 s).
# Thresholds and what they measure on the room's bakes: scripts/mip_bleed.py.
set -euo pipefail
usage() {
  echo "usage: $0 OUTDIR [--browser view3dscene|x_ite] [--expect-bleeding] [--max-level L|all] [--size WxH] [--keep DIR]" >&2
  exit 2
}
[ $# -ge 1 ] || usage
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
outdir="$1"
shift
expect=() level=(--max-level 4) keep="" browser=view3dscene sizes="1280x960 320x240"
while [ $# -gt 0 ]; do
  case "$1" in
    --size)
      [ $# -ge 2 ] && [[ "$2" =~ ^[0-9]+x[0-9]+$ ]] || usage
      sizes="$2"
      shift
      ;;
    --browser)
      [ $# -ge 2 ] && { [ "$2" = view3dscene ] || [ "$2" = x_ite ]; } || usage
      browser="$2"
      shift
      ;;
    --expect-bleeding) expect=(--expect-bleeding) ;;
    --max-level)
      [ $# -ge 2 ] || usage
      if [ "$2" = all ]; then level=(); else level=(--max-level "$2"); fi
      shift
      ;;
    --keep)
      [ $# -ge 2 ] || usage
      keep="$2"
      shift
      ;;
    *) usage ;;
  esac
  shift
done
if [ ! -f "$outdir/scene.wrl" ]; then
  echo "mip_bleed: $outdir/scene.wrl: no such file" >&2
  exit 2
fi
python="$("$ROOT/scripts/python_env.sh")"
if [ "$browser" = x_ite ]; then
  . "$ROOT/scripts/install.sh"
  browser_install mip_bleed || exit 2
fi
# render DIR OUT.png FILE SIZE: FILE of DIR as the browser shows it at SIZE.
render() {
  if [ "$browser" = x_ite ]; then
    timeout 300 node "$ROOT/scripts/x_ite_render.mjs" "$1" "$3" "$2" "$4"
  else
    RENDER_VRML_GEOMETRY="$4" "$ROOT/scripts/render_vrml.sh" "$1" "$2" "$3" >/dev/null
  fi
}
if [ -n "$keep" ]; then
  mkdir -p "$keep"
  work="$(cd "$keep" && pwd)"
else
  work="$(mktemp -d)"
  trap 'rm -rf "$work"' EXIT
fi
rm -rf "$work/reference"
start=$SECONDS
"$python" "$ROOT/scripts/mip_bleed.py" reference "$outdir" "$work/reference"
echo "mip_bleed: reference scene written in $((SECONDS - start)) s"
status=0
[ -n "$keep" ] || echo "mip_bleed: (the pictures are removed at the end; --keep DIR keeps them)"
for size in $sizes; do
  start=$SECONDS
  render "$outdir" "$work/render_$size.png" scene.wrl "$size"
  render "$work/reference" "$work/reference_$size.png" scene.wrl "$size"
  render "$work/reference" "$work/texels_$size.png" texels.wrl "$size"
  echo "mip_bleed: $size: three $browser renders in $((SECONDS - start)) s"
  # Exit 1: bleeding found (none found with --expect-bleeding); 2: an error. Each size on its own.
  rc=0
  "$python" "$ROOT/scripts/mip_bleed.py" judge "$work/render_$size.png" \
    "$work/reference_$size.png" "$work/diagnostic_$size.png" --texels "$work/texels_$size.png" \
    ${level[@]+"${level[@]}"} ${expect[@]+"${expect[@]}"} || rc=$?
  if [ "$rc" -eq 2 ]; then
    exit 2
  fi
  if [ ${#expect[@]} -eq 0 ]; then
    [ "$rc" -eq 0 ] || status=1
  else
    # With --expect-bleeding, bleeding at either size is enough.
    [ "$rc" -ne 0 ] || found=1
  fi
done
if [ ${#expect[@]} -ne 0 ]; then
  if [ -n "${found:-}" ]; then
    echo "mip_bleed: bleeding found, as expected"
    exit 0
  fi
  echo "mip_bleed: no bleeding found, but it was expected" >&2
  exit 1
fi
if [ "$status" -ne 0 ]; then
  echo "mip_bleed: $outdir shows mipmap bleeding" >&2
else
  echo "mip_bleed: no mipmap bleeding in $outdir"
fi
exit "$status"
