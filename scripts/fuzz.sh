#!/usr/bin/env bash
# Fuzzes the reader and a whole bake of tiny scenes with cargo-fuzz (libFuzzer, nightly):
# `scripts/fuzz.sh [SECONDS]` runs each target for SECONDS (default 600), seeded with the
# hand-made inputs of tests/data and tests/bad. A crash, hang (> 20 s) or allocation over 4 GiB
# stops its target and leaves the input in fuzz/artifacts/TARGET/; keep it in tests/bad/ with
# its expected message once fixed. Not part of the test suite (it needs nightly and minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz
for target in read bake; do
  corpus="fuzz/corpus/$target"
  mkdir -p "$corpus"
  cp -n tests/data/*.glb tests/data/*.gltf tests/bad/*.glb tests/bad/*.gltf "$corpus/" 2>/dev/null || true
  echo "== fuzz $target for $seconds s"
  (cd fuzz && cargo +nightly fuzz run "$target" "../$corpus" -- \
    -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 -max_len=65536)
done
