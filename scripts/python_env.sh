#!/usr/bin/env bash
# Prints the path of a Python with the packages the cross-check scripts need, creating the
# virtual environment <repo>/.tools/venv (gitignored) from PyPI on first use.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.tools/venv"
PACKAGES=(trimesh==5.2.4 numpy==2.4.6 pillow==13.0.0)
STAMP="$VENV/.packages"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "${PACKAGES[*]}" ]; then
  echo "python_env: creating $VENV (${PACKAGES[*]})" >&2
  python3 -m venv "$VENV" >&2
  "$VENV/bin/pip" install --quiet --disable-pip-version-check "${PACKAGES[@]}" >&2
  echo "${PACKAGES[*]}" >"$STAMP"
fi
echo "$VENV/bin/python"
