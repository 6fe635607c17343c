#!/usr/bin/env python3
"""Judge what scripts/report_browser.mjs saw of a bake's report.html in Chromium.

Usage: check_browser.py OUTDIR SEEN REFERENCE.png [--expect-mismatch]
  OUTDIR     the bake's folder (its scene.wrl names the viewpoints the live view must list)
  SEEN       report_browser.mjs's folder: result.json and a canvas picture per scene
  REFERENCE  view3dscene's render of OUTDIR/scene.wrl from its first viewpoint, at the canvas's
             size (scripts/render_vrml.sh with RENDER_VRML_GEOMETRY)

Checks, each printed on a line of its own:
  - the page logged no console errors, failed requests or HTTP errors;
  - every scene of the live view loaded in X_ITE and lists the VRML's viewpoints, in order;
  - choosing the list's last viewpoint changes the picture (by more than 10 times MAX_MEAN);
  - every scene's canvas shows something (at least 10 % of pixels off the background colour);
  - every scene's canvas matches the reference: compared in 4x4-pixel blocks (which leaves out
    single-pixel differences at silhouettes, where the two browsers' rasterisers and texture
    filters legitimately differ), the mean largest-channel difference is at most MAX_MEAN levels
    and at most MAX_OFF of the blocks differ by more than OFF_LEVELS levels. On the room, a good
    bake measures 0.6 levels and 0.2 % in X_ITE's VRML97 and 0.4 levels and 0.1 % in its glTF;
    one atlas's texture path broken measures 45-63 levels and 20-31 %.
Exit 0 when all pass. With --expect-mismatch (the self-test on a deliberately broken bake),
exit 0 only when every scene's picture fails the reference comparison.
"""
import json
import re
import sys
from pathlib import Path

import numpy as np
from PIL import Image

BLOCK = 4
MAX_MEAN = 2.0
OFF_LEVELS = 16.0
MAX_OFF = 0.01
MIN_COVER = 0.10


def blocks(image):
    h, w = image.shape[0] // BLOCK * BLOCK, image.shape[1] // BLOCK * BLOCK
    x = image[:h, :w].reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, -1)
    return x.mean(axis=(1, 3))


def load(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(np.float64)


def main(argv):
    expect_mismatch = "--expect-mismatch" in argv
    args = [a for a in argv if a != "--expect-mismatch"]
    if len(args) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    outdir, seen, reference = Path(args[0]), Path(args[1]), Path(args[2])
    result = json.loads((seen / "result.json").read_text())
    wrl = (outdir / "scene.wrl").read_text(encoding="utf-8")
    expected_views = re.findall(r'Viewpoint \{[^\n]*description "((?:[^"\\]|\\.)*)"', wrl)
    ref = load(reference)
    failures, mismatched = [], 0

    def check(ok, text):
        # On the broken bake only the picture comparison is judged: its 404s are expected.
        print(("ok    " if ok else "seen  " if expect_mismatch else "FAIL  ") + text)
        if not ok:
            failures.append(text)

    check(not result["console"], f"console: {len(result['console'])} errors {result['console'][:4]}")
    check(len(result["scenes"]) == 2, f"scenes: {[s['file'] for s in result['scenes']]}")
    for scene in result["scenes"]:
        name = scene["file"]
        check(scene["state"] == "loaded", f"{name}: {scene['state']} in X_ITE")
        check(
            scene["viewpoints"] == expected_views,
            f"{name}: viewpoints {scene['viewpoints']} (scene.wrl: {expected_views})",
        )
        picture = load(seen / scene["picture"])
        if len(scene["viewpoints"]) > 1:
            last = load(seen / scene["last_picture"])
            moved = float(np.abs(blocks(last) - blocks(picture)).max(axis=2).mean())
            check(
                moved > 10 * MAX_MEAN,
                f"{name}: viewpoint {scene['viewpoints'][-1]!r} chosen in the list shows another "
                f"picture ({moved:.1f} levels from the default's on average)",
            )
        background = picture[0, 0]
        cover = float((np.abs(picture - background).max(axis=2) > 8).mean())
        check(cover >= MIN_COVER, f"{name}: {100 * cover:.1f} % of the canvas shows the scene")
        if picture.shape != ref.shape:
            check(False, f"{name}: canvas {picture.shape[:2]} against reference {ref.shape[:2]}")
            mismatched += 1
            continue
        d = np.abs(blocks(picture) - blocks(ref)).max(axis=2)
        mean, off = float(d.mean()), float((d > OFF_LEVELS).mean())
        match = mean <= MAX_MEAN and off <= MAX_OFF
        mismatched += not match
        text = (
            f"{name}: against view3dscene, {mean:.2f} levels on average (at most {MAX_MEAN}), "
            f"{100 * off:.2f} % of {BLOCK}x{BLOCK} blocks off by more than {OFF_LEVELS:.0f} "
            f"(at most {100 * MAX_OFF:.0f} %)"
        )
        if expect_mismatch:
            print(("ok    " if not match else "FAIL  ") + "(must differ) " + text)
        else:
            check(match, text)
    if expect_mismatch:
        if mismatched == len(result["scenes"]) and result["scenes"]:
            print("self-test: the broken bake fails the screenshot check, as it must")
            return 0
        print("self-test: the broken bake passed the screenshot check", file=sys.stderr)
        return 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
