#!/usr/bin/env bash
# Re-vendor X_ITE (npm `x_ite`, MIT; a web X3D/VRML97 and glTF browser by Holger Seelig) into
# assets/x_ite/, which `lumatlas view` serves (embedded in the binary) so that the report's live
# view works with no network. Only the files a bake's scenes need are kept: the minified browser
# and its stylesheet, its icons and PT Sans font, the two components it loads for its own
# overlays (Scripting, Text), the tangent generator and the PBR lookup tables it fetches for
# glTF, and the licences. Run it to move to another version (and update X_ITE_VERSION below and
# the file list in src/view.rs; tests/view.rs checks the two agree).
# Usage: scripts/vendor_x_ite.sh
set -euo pipefail
X_ITE_VERSION="15.0.1"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# npm checks the tarball against the registry's integrity hash.
(cd "$work" && npm pack --silent "x_ite@$X_ITE_VERSION" >/dev/null && tar xzf "x_ite-$X_ITE_VERSION.tgz")
dist="$work/package/dist"
dest="$ROOT/assets/x_ite"
rm -rf "$dest"
mkdir -p "$dest"
files=(
  x_ite.min.js x_ite.css LICENSE.md
  assets/images/*.svg
  assets/fonts/PT_Sans/OFL.txt assets/fonts/PT_Sans/*.woff2
  assets/components/ScriptingComponent.min.js assets/components/TextComponent.min.js
  assets/lib/mikktspace_bg.wasm assets/lib/lut_ggx.png assets/lib/lut_charlie.png
  assets/linetype/linetypes.png
)
cd "$dist"
for f in ${files[@]}; do
  mkdir -p "$dest/$(dirname "$f")"
  cp "$f" "$dest/$f"
done
echo "$X_ITE_VERSION" >"$dest/VERSION"
(cd "$dest" && find . -type f ! -name VERSION | sed 's|^\./||' | LC_ALL=C sort)
