#!/usr/bin/env bash
# The whole test suite: formatting and lints, the Rust tests, and the Khronos glTF validator on
# the committed samples and a generated cabin. Installs what it needs (see validate_gltf.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

echo "== cargo fmt --check"
cargo fmt --check
echo "== cargo clippy -D warnings"
cargo clippy --release --all-targets --quiet -- -D warnings
echo "== cargo test --release"
cargo test --release
echo "== glTF validator on the samples"
cabin="$(mktemp -d)/cabin.glb"
cargo run --release --quiet -- sample cabin --triangles 100000 -o "$cabin"
scripts/validate_gltf.sh --max-warnings 0 samples/cornell.glb samples/room.glb "$cabin"
