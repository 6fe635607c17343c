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
PKG_JSON="$PREFIX/node_modules/gltf-validator/package.json"

# Node.js comes from Debian's packages when the machine lacks it (CI runs as root).
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "validate_gltf: installing nodejs and npm with apt-get" >&2
    apt-get update -qq >&2 && apt-get install -y -qq nodejs npm >&2
  fi
fi
for tool in node npm; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "validate_gltf: '$tool' not found on PATH (Node.js >= 18 is required)" >&2
    exit 2
  fi
done

installed_version() {
  [ -f "$PKG_JSON" ] || return 0
  node -e 'process.stdout.write(String(require(process.argv[1]).version))' "$PKG_JSON" 2>/dev/null || true
}

if [ "$(installed_version)" != "$GLTF_VALIDATOR_VERSION" ]; then
  echo "validate_gltf: installing gltf-validator@$GLTF_VALIDATOR_VERSION into $PREFIX" >&2
  mkdir -p "$PREFIX"
  log="$(mktemp)"
  if ! npm install --prefix "$PREFIX" --save-exact --no-audit --no-fund --loglevel=error \
      "gltf-validator@$GLTF_VALIDATOR_VERSION" >"$log" 2>&1; then
    cat "$log" >&2
    rm -f "$log"
    echo "validate_gltf: npm install of gltf-validator@$GLTF_VALIDATOR_VERSION failed" >&2
    exit 2
  fi
  rm -f "$log"
fi

GLTF_VALIDATOR_PREFIX="$PREFIX" exec node "$ROOT/scripts/validate_gltf.mjs" "$@"
