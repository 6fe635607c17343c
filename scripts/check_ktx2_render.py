#!/usr/bin/env python3
"""Judge scripts/threejs_ktx2.mjs's renders: the KTX2 bake, as three.js shows it, must be the
PNG bake's picture within a bound, and three must really show the KTX2 files (compressed
textures with the file's whole mip chain), not fall back to the PNGs.

Measures, per camera, in 8-bit sRGB levels of the screenshot (each pixel's largest channel
difference): the mean absolute difference and its 99th percentile.

Usage: scripts/check_ktx2_render.py RENDERS --max-mean M --max-p99 P   (python_env.sh's Python)
Exit 1 when a bound fails, three reported an error, or a texture is not compressed."""
import argparse
import json
import os
import sys

import numpy as np
from PIL import Image


def load(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("renders")
    parser.add_argument("--max-mean", type=float, required=True)
    parser.add_argument("--max-p99", type=float, required=True)
    args = parser.parse_args()
    with open(os.path.join(args.renders, "result.json")) as f:
        result = json.load(f)
    failures = []
    if result.get("console"):
        failures.append(f"three reported: {result['console'][:3]}")
    textures = result.get("textures", [])
    if not textures:
        failures.append("no textures seen")
    for t in textures:
        full = max(t["width"], t["height"]).bit_length()
        if not t["compressed"] or t["levels"] != full:
            failures.append(f"a texture is not the KTX2 file's: {t} (full chain {full} levels)")
    formats = sorted({str(t["format"]) for t in textures})
    print(f"three r{result.get('three')}: {len(textures)} KTX2 atlases as {', '.join(formats)}")
    cameras = result.get("cameras", [])
    if not cameras:
        failures.append("no cameras rendered")
    for k, name in enumerate(cameras):
        png = load(os.path.join(args.renders, f"png_{k}.png"))
        ktx2 = load(os.path.join(args.renders, f"ktx2_{k}.png"))
        diff = np.abs(ktx2 - png).max(axis=2)
        mean, p99 = float(diff.mean()), float(np.percentile(diff, 99))
        print(f"  camera {k} ({name}): KTX2 against PNG, mean {mean:.2f}, p99 {p99:.1f} levels "
              f"(bounds {args.max_mean}, {args.max_p99})")
        if mean > args.max_mean or p99 > args.max_p99:
            failures.append(f"camera {k}: mean {mean:.2f}, p99 {p99:.1f}")
    for f in failures:
        print(f"FAIL: {f}")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
