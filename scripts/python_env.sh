#!/usr/bin/env bash
# Prints the path of a Python with the packages the cross-check scripts need, creating the
# virtual environment <repo>/.tools/venv (gitignored) from PyPI on first use, and updating it
# when the pins below change (the stamp file .tools/venv/.packages holds what was installed).
#
# scripts/check_lightmap.py: trimesh, numpy, pillow.
# scripts/crosscheck.py: also pyrender (offscreen through OSMesa: Debian's libosmesa6, installed
#   here with apt-get when missing and running as root), rtree (trimesh's triangle bounds tree,
#   to find the output triangle under a point), matplotlib (colour maps; other scripts plot).
# pyrender 0.1.45 pins PyOpenGL 3.1.0, which cannot use OSMesa; PyOpenGL is installed again
# over it, without dependencies, at the version below.
# Every package is pinned, the dependencies too, so the environment is the same everywhere.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.tools/venv"
PACKAGES=(
  trimesh==5.2.4 numpy==2.4.6 pillow==13.0.0
  pyrender==0.1.45 rtree==1.4.1 matplotlib==3.11.2
  # pyrender's dependencies
  scipy==1.17.1 networkx==3.6.1 pyglet==2.1.19 freetype-py==2.5.1 imageio==2.38.2 six==1.17.0
  PyOpenGL==3.1.0
  # matplotlib's dependencies
  contourpy==1.3.3 cycler==0.12.1 fonttools==4.69.1 kiwisolver==1.5.1 packaging==26.4
  pyparsing==3.3.3 python-dateutil==4.0.0 tzdata==2026.6
)
OVERRIDES=(PyOpenGL==3.1.10)
STAMP="$VENV/.packages"
WANT="${PACKAGES[*]} | ${OVERRIDES[*]}"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  echo "python_env: creating $VENV (${PACKAGES[*]}; then ${OVERRIDES[*]} without dependencies)" >&2
  python3 -m venv "$VENV" >&2
  pip=("$VENV/bin/pip" install --quiet --disable-pip-version-check)
  "${pip[@]}" "${PACKAGES[@]}" >&2
  "${pip[@]}" --no-deps "${OVERRIDES[@]}" >&2
  echo "$WANT" >"$STAMP"
fi
# pyrender renders offscreen through OSMesa (PYOPENGL_PLATFORM=osmesa): Debian's libosmesa6.
. "$ROOT/scripts/install.sh"
if ! ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; then
  if ! apt_install python_env libosmesa6; then
    echo "python_env: warning: libOSMesa not found (apt-get install libosmesa6); pyrender will not render" >&2
  fi
fi
echo "$VENV/bin/python"
