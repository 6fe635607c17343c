#!/usr/bin/env bash
# Validate glTF/GLB files with the Khronos glTF-Validator (npm `gltf-validator`).
#
# Usage: scripts/validate_gltf.sh [--max-warnings K] FILE [FILE...]
#
# Prints "FILE: N errors, N warnings, N infos" per file, followed by up to 20
# error/warning messages. Exits 1 if any file has errors (or, with
# --max-warnings K, more than K warnings), 2 on usage errors / missing files.
# The validator is installed on first use into <repo>/.tools/node (gitignored).
set -euo pipefail

GLTF_VALIDATOR_VERSION="2.0.0-dev.3.10"

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PREFIX="$ROOT/.tools/node"

. "$ROOT/scripts/install.sh"
node_install validate_gltf || exit 2
npm_install validate_gltf "$PREFIX" gltf-validator "$GLTF_VALIDATOR_VERSION" || exit 2

GLTF_VALIDATOR_PREFIX="$PREFIX" exec node "$ROOT/scripts/validate_gltf.mjs" "$@"
