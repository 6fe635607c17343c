#!/usr/bin/env bash
# KTX2 atlases as viewers get them: bakes INPUT as PNG and as --texture-format ktx2-uastc and
# ktx2-etc1s, validates their glTF (npm gltf-validator) and, where a Khronos `ktx` tool is
# installed (KTX=/path/to/ktx, or ktx on PATH: no registry packages it), their KTX2 files with
# `ktx validate --gltf-basisu`; then renders each KTX2 bake against the PNG bake in three.js
# (headless Chromium, KTX2Loader with the Basis transcoder of three's npm package) and judges
# them with scripts/check_ktx2_render.py: three must show the KTX2 files themselves, within a
# bound of the PNG bake's picture.
# Usage: [KTX2_TEST_PNG=DIR] scripts/ktx2_test.sh LUMATLAS INPUT [BAKE OPTIONS...]
# Installs Chromium (apt-get, as root), puppeteer-core and three as threejs_test.sh does.
set -euo pipefail
THREE_VERSION="${THREE_VERSION:-0.187.0}"
if [ $# -lt 2 ]; then
  echo "usage: $0 LUMATLAS INPUT [BAKE OPTIONS...]" >&2
  exit 2
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
lumatlas="$1"
input="$2"
shift 2

. "$ROOT/scripts/install.sh"
browser_install ktx2_test || exit 2
npm_install ktx2_test "$ROOT/.tools/three" three "$THREE_VERSION" || exit 2
python="$("$ROOT/scripts/python_env.sh")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

ktx="${KTX:-$(command -v ktx || true)}"
# KTX2_TEST_PNG: an existing PNG bake of INPUT with the same options (the suite's own).
png="${KTX2_TEST_PNG:-$work/png}"
[ -n "${KTX2_TEST_PNG:-}" ] || "$lumatlas" bake -q "$input" -o "$png" --no-html "$@"
# Per codec, the bound on the rendered picture against the PNG bake's (mean, p99 levels):
# measured on the room (uastc mean 0.33-0.62, p99 2-4; etc1s 1.02-2.73, p99 6-8; the far
# overview camera reads coarse levels, where three's box mipmaps of the PNG mix charts and the
# file's chain does not), with a margin.
for codec in uastc:0.8:6 etc1s:3.2:10; do
  IFS=: read -r name mean p99 <<<"$codec"
  out="$work/$name"
  "$lumatlas" bake -q "$input" -o "$out" --no-html --texture-format "ktx2-$name" "$@"
  "$ROOT/scripts/validate_gltf.sh" --max-warnings 0 "$out/scene.gltf"
  if [ -n "$ktx" ]; then
    for f in "$out"/atlas_*.ktx2; do
      "$ktx" validate --gltf-basisu --warnings-as-errors "$f" >/dev/null ||
        { echo "ktx validate: $f" >&2; "$ktx" validate --gltf-basisu "$f" >&2; exit 1; }
    done
    echo "ktx validate --gltf-basisu: $(ls "$out"/atlas_*.ktx2 | wc -l) files of ktx2-$name, 0 errors, 0 warnings"
  else
    echo "ktx validate: no Khronos ktx tool here (KTX=...); tests/ktx2_output.rs checks its rules"
  fi
  THREE_PREFIX="$ROOT/.tools/three" timeout 600 node "$ROOT/scripts/threejs_ktx2.mjs" \
    "$png" "$out" "$work/renders_$name"
  echo "ktx2-$name in three.js:"
  "$python" "$ROOT/scripts/check_ktx2_render.py" "$work/renders_$name" --max-mean "$mean" --max-p99 "$p99"
done
