#!/usr/bin/env bash
# The whole test suite: formatting and lints, the Rust tests, the Khronos glTF validator on the
# samples and their bakes, the baked VRML in a real VRML97 browser, and the cross-checks with
# other people's tools (trimesh, pyrender, view3dscene, X_ITE and three.js in Chromium), including
# proof that they can fail, and the interop test with gltf-transform and gltfpack's files.
# Installs what it needs (see validate_gltf.sh, render_vrml.sh, browser_test.sh,
# threejs_test.sh, interop.sh and python_env.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

echo "== cargo fmt --check"
cargo fmt --check --all
echo "== cargo clippy -D warnings"
cargo clippy --release --workspace --all-targets --quiet -- -D warnings
echo "== the library without its default features (no sample scenes: no bvh, no nalgebra)"
cargo check --release --lib --no-default-features --quiet
if cargo tree --no-default-features -e normal --prefix none | grep -qE '^(bvh|nalgebra) '; then
  echo "bvh or nalgebra is still a dependency without the sample feature" >&2
  exit 1
fi
echo "== cargo test --release"
cargo test --release --workspace
echo "== glTF validator on the samples"
cabin="$(mktemp -d)/cabin.glb"
cargo run --release --quiet -- sample cabin --triangles 100000 -o "$cabin"
# The same sample as .gltf + .bin.
split="$(dirname "$cabin")/cornell.gltf"
cargo run --release --quiet -- sample cornell -o "$split"
classroom="$(dirname "$cabin")/classroom.glb"
cargo run --release --quiet -- sample classroom -o "$classroom"
scripts/validate_gltf.sh --max-warnings 0 samples/cornell.glb samples/room.glb samples/gallery.glb \
  "$cabin" "$split" "$classroom"
echo "== bake the room; validate its glTF in both modes; render its VRML in view3dscene"
out="$(mktemp -d)"
cargo run --release --quiet -- bake samples/room.glb -o "$out"
scripts/validate_gltf.sh --max-warnings 0 "$out/scene.gltf"
lightmap="$(mktemp -d)"
cargo run --release --quiet -- bake samples/room.glb -o "$lightmap" --gltf-mode lightmap
scripts/validate_gltf.sh --max-warnings 0 "$lightmap/scene.gltf"
"$(scripts/python_env.sh)" scripts/check_lightmap.py "$lightmap"
scripts/render_vrml.sh "$out" "$out/view3dscene.png"
python3 scripts/check_image.py "$out/view3dscene.png"
echo "== mipmap bleeding in view3dscene at 1280x960 and 320x240: none up to the default 3 mip levels; without the mip-safe layout, some (the detector's self-test)"
scripts/mip_bleed.sh "$out" --max-level 3
unsafe="$(mktemp -d)"
cargo run --release --quiet -- bake samples/room.glb -o "$unsafe" --mip-levels 0 --no-html
scripts/mip_bleed.sh "$unsafe" --max-level 3 --expect-bleeding --size 1280x960
echo "== mipmap bleeding in X_ITE (headless Chromium) at 1280x960 and 320x240: the same"
scripts/mip_bleed.sh "$out" --browser x_ite --max-level 3
scripts/mip_bleed.sh "$unsafe" --browser x_ite --max-level 3 --expect-bleeding --size 1280x960
echo "== the room's report.html in Chromium through lumatlas view: both scenes in X_ITE against view3dscene"
# The top of the report as Chromium shows it; LUMATLAS_BLESS=1 makes it the README's picture.
screenshot="target/report-screenshot.png"
scripts/browser_test.sh target/release/lumatlas "$out" "$screenshot"
if [ -n "${LUMATLAS_BLESS:-}" ]; then
  cp "$screenshot" docs/report.png
fi
echo "== the lightmap mode in three.js (Chromium): it matches the unlit bake, without banding"
scripts/threejs_test.sh target/release/lumatlas samples/room.glb
echo "== KTX2 atlases (UASTC, ETC1S): glTF validator, ktx validate where installed, three.js KTX2Loader against the PNG bake"
KTX2_TEST_PNG="$out" scripts/ktx2_test.sh target/release/lumatlas samples/room.glb
echo "== cross-checks with trimesh, pyrender and view3dscene"
python="$(scripts/python_env.sh)"
"$python" scripts/crosscheck.py samples/room.glb "$out"
cornell="$(mktemp -d)"
cargo run --release --quiet -- bake samples/cornell.glb -o "$cornell"
# --selftest also corrupts copies of the output and requires each to fail the checks.
"$python" scripts/crosscheck.py samples/cornell.glb "$cornell" --selftest
# The gallery: curved charts, simplified, base colour textures finer than the atlas, so the
# output lies off the input and the self-report's matching input point is tested where it can
# go wrong (about a minute: the bake, then the checks).
gallery="$(mktemp -d)"
cargo run --release --quiet -- bake samples/gallery.glb -o "$gallery"
"$python" scripts/crosscheck.py samples/gallery.glb "$gallery"
echo "== interop: what gltf-transform and gltfpack write bakes as the unprocessed input displays"
# Variants of the Cornell box and the room (quantized, meshopt, Draco, WebP, instanced, morphed,
# skinned, COLOR_0, …), each bake compared with the plain input's by sampling the displayed
# atlases (about 2.5 minutes).
scripts/interop.sh target/release/lumatlas
