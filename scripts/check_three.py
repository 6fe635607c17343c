#!/usr/bin/env python3
"""Judge scripts/threejs_lightmap.mjs's renders: the lightmap bake, shown by three.js with
MeshLambertMaterial, must look like the unlit bake (issue 13's measures, in 8-bit sRGB levels
of the screenshot, each pixel's largest channel difference):

- mean absolute difference over the whole screenshot at most 1 level;
- p99 over the untextured surfaces (the mask's white: painted walls, ceiling) at most 4 levels;
- no banding: of the surface pixels the unlit render shows below 80 levels, at most 3 % differ
  from it by 2 levels or more (an 8-bit linear lightmap, whose steps are 11 % apart at 9/255,
  makes contour rings there: 16-19 %).

It also prints, as information, how far MeshStandardMaterial (as GLTFLoader makes it) falls
below Lambert in linear light: three.js r186 and later take the specular lobe's energy from
the lightmap's diffuse light (README, "Lightmap convention").

Usage: scripts/check_three.py RENDERS [--expect-banding]   (the Python of python_env.sh)
  --expect-banding  the self-test: the renders are of an 8-bit lightmap, and the banding
                    measure must fail (exit 1 if it passes)."""
import json
import os
import sys

import numpy as np
from PIL import Image

MEAN_MAX = 1.0
P99_UNTEXTURED_MAX = 4.0
DIM_BELOW = 80
BAND_LEVELS = 2
BANDED_MAX = 0.03


def load(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def linear(levels):
    c = levels.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def judge(renders, k):
    unlit = load(os.path.join(renders, f"unlit_{k}.png"))
    lambert = load(os.path.join(renders, f"lightmap_{k}_lambert.png"))
    standard = load(os.path.join(renders, f"lightmap_{k}_standard.png"))
    mask = load(os.path.join(renders, f"mask_{k}.png"))
    surface = mask.max(axis=2) > 128
    untextured = surface & (mask.min(axis=2) > 128)
    textured = surface & ~untextured
    diff = np.abs(lambert - unlit).max(axis=2)
    dim = surface & (unlit.max(axis=2) < DIM_BELOW)
    m = {
        "surface": float(surface.mean()),
        "mean": float(diff.mean()),
        "p99_untextured": float(np.percentile(diff[untextured], 99)) if untextured.any() else 0.0,
        "p99_textured": float(np.percentile(diff[textured], 99)) if textured.any() else 0.0,
        "dim": int(dim.sum()),
        "banded": float((diff[dim] >= BAND_LEVELS).mean()) if dim.any() else 0.0,
    }
    # Linear light on the untextured surfaces the unlit render shows unclipped, well above black.
    lit = untextured & (unlit.max(axis=2) < 250) & (unlit.min(axis=2) > 20)
    if lit.any():
        u, lam, std = (linear(x)[lit].sum(axis=1) for x in (unlit, lambert, standard))
        m["lambert_over_unlit"] = float(np.median(lam / u))
        m["standard_over_lambert"] = float(np.median(std / lam))
        m["standard_over_lambert_p5"] = float(np.percentile(std / lam, 5))
    m["ok_mean"] = m["mean"] <= MEAN_MAX
    m["ok_p99"] = m["p99_untextured"] <= P99_UNTEXTURED_MAX
    m["ok_banding"] = m["banded"] <= BANDED_MAX
    return m


def main():
    args = sys.argv[1:]
    expect_banding = "--expect-banding" in args
    args = [a for a in args if a != "--expect-banding"]
    if len(args) != 1:
        raise SystemExit(__doc__)
    renders = args[0]
    result = json.load(open(os.path.join(renders, "result.json")))
    problems = [f"console: {c}" for c in result["console"]]
    if not result["cameras"]:
        problems.append("the scene has no camera")
    banding_failed = False
    for k, name in enumerate(result["cameras"]):
        m = judge(renders, k)
        print(
            f"three.js r{result['three']}, camera {k} ({name}): {m['surface']:.0%} surface; "
            f"|lightmap - unlit| mean {m['mean']:.2f} levels (<= {MEAN_MAX}), p99 untextured "
            f"{m['p99_untextured']:.1f} (<= {P99_UNTEXTURED_MAX}), p99 textured "
            f"{m['p99_textured']:.1f}; dim pixels {m['dim']}, {m['banded']:.1%} of them "
            f">= {BAND_LEVELS} levels off (<= {BANDED_MAX:.0%})"
        )
        if "lambert_over_unlit" in m:
            print(
                f"  linear light, untextured: Lambert / unlit {m['lambert_over_unlit']:.4f}; "
                f"Standard / Lambert {m['standard_over_lambert']:.4f} "
                f"(5th percentile {m['standard_over_lambert_p5']:.4f})"
            )
        if k > 1:
            # The overview from outside: issue 13 measures the input camera and the inside view.
            continue
        if not m["ok_banding"]:
            banding_failed = True
        if expect_banding:
            continue
        for key, what in (("ok_mean", "mean"), ("ok_p99", "p99 untextured"), ("ok_banding", "banding")):
            if not m[key]:
                problems.append(f"camera {k}: {what} out of bounds")
    if expect_banding:
        if not banding_failed:
            problems.append("self-test: the 8-bit lightmap passed the banding measure")
        else:
            print("self-test: the 8-bit lightmap fails the banding measure, as it must")
    for p in problems:
        print(f"check_three: FAIL {p}")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
