#!/usr/bin/env bash
# Interop: lumatlas bakes what other people's glTF tools write. Makes variants of the committed
# samples with npm @gltf-transform/cli and gltfpack (quantize, meshopt, draco, webp, instance,
# optimize, weld, dedup, prune, flatten, join, reorder, sparse; gltfpack, -c, -noq) and by our own
# edits (illuminance as COLOR_0, morph targets, a skin, a texture transform, broken controls),
# bakes each and compares its display with the bake of the unprocessed input; see
# scripts/interop.py, whose top holds the variants and what is expected of each.
#
# Usage: scripts/interop.sh [LUMATLAS] [interop.py options: --only a,b --keep --workdir DIR ...]
#   LUMATLAS: the binary to test (default target/release/lumatlas).
# Exits 1 if a variant's result does not match its expectation, 2 on usage or set-up errors.
# The tools are installed on first use, at the versions below, into <repo>/.tools/interop
# (gitignored); Node.js from Debian's packages when missing (as root).
set -euo pipefail

GLTF_TRANSFORM_VERSION="4.5.1"
GLTFPACK_VERSION="1.3.0"

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PREFIX="$ROOT/.tools/interop"

LUMATLAS="$ROOT/target/release/lumatlas"
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then
  LUMATLAS="$1"
  shift
fi
if [ ! -x "$LUMATLAS" ]; then
  echo "interop: $LUMATLAS is not an executable (cargo build --release, or pass the binary)" >&2
  exit 2
fi

. "$ROOT/scripts/install.sh"
node_install interop || exit 2
npm_install interop "$PREFIX" @gltf-transform/cli "$GLTF_TRANSFORM_VERSION" || exit 2
npm_install interop "$PREFIX" gltfpack "$GLTFPACK_VERSION" || exit 2

python="$("$ROOT/scripts/python_env.sh")"
exec "$python" "$ROOT/scripts/interop.py" --lumatlas "$LUMATLAS" --tools "$PREFIX" "$@"
