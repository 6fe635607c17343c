#!/usr/bin/env python3
"""Bake a scene over a grid of budgets and thresholds; tabulate and plot error against time and
against texture memory.

Usage: scripts/speed_vs_error.py SCENE.glb OUTDIR [--quick]
Writes OUTDIR/speed_vs_error.md (a Markdown table) and OUTDIR/speed_vs_error.png, and leaves
each bake in OUTDIR/runs/. Run with the Python of scripts/python_env.sh (matplotlib)."""
import argparse
import json
import os
import subprocess
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUDGETS = [(1, 512), (2, 512), (4, 1024), (16, 1024), (16, 2048), (50, 2048)]
THRESHOLDS = [1, 2, 4, 8]


def bake(binary, scene, out, atlases, size, threshold):
    start = time.perf_counter()
    result = subprocess.run(
        [binary, "bake", scene, "-o", out, "--atlases", str(atlases), "--atlas-size", str(size),
         "--threshold", str(threshold)],
        capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if result.returncode != 0:
        return None, seconds, result.stderr.strip()
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f), seconds, ""


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scene")
    parser.add_argument("outdir")
    parser.add_argument("--quick", action="store_true", help="thresholds 2 and 8 only")
    args = parser.parse_args()
    binary = os.path.join(ROOT, "target", "release", "lumatlas")
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    os.makedirs(args.outdir, exist_ok=True)
    thresholds = [2, 8] if args.quick else THRESHOLDS
    rows = []
    for atlases, size in BUDGETS:
        for threshold in thresholds:
            out = os.path.join(args.outdir, "runs", f"{atlases}x{size}_t{threshold}")
            report, seconds, error = bake(binary, args.scene, out, atlases, size, threshold)
            if report is None:
                print(f"{atlases}x{size} t{threshold}: failed: {error}", file=sys.stderr)
                rows.append((atlases, size, threshold, seconds, None, None, None, None, error))
                continue
            texels = sum(a["width"] * a["height"] for a in report["atlases"])
            e = report["error"]
            rows.append((atlases, size, threshold, seconds, report["peak_rss_bytes"], texels, e["psnr"], e["p999"], ""))
            print(f"{atlases}x{size} t{threshold}: {seconds:.1f} s, {texels / 1e6:.2f} Mtexels, "
                  f"PSNR {e['psnr']:.1f} dB, p99.9 {e['p999']:.1f}", file=sys.stderr)

    name = os.path.basename(args.scene)
    lines = [f"Scene `{name}`; `lumatlas bake` with `--atlases N --atlas-size S --threshold T`, "
             "other options at their defaults. Time is the whole run (wall clock).", "",
             "| atlases × size | threshold | time (s) | peak RSS (MB) | atlas texels (M) | PSNR (dB) | p99.9 (levels) |",
             "|---|---|---|---|---|---|---|"]
    for atlases, size, threshold, seconds, rss, texels, psnr, p999, error in rows:
        if psnr is None:
            lines.append(f"| {atlases} × {size} | {threshold} | {seconds:.1f} | — | — | fails: budget too small | — |")
        else:
            lines.append(f"| {atlases} × {size} | {threshold} | {seconds:.1f} | {rss / 1e6:.0f} | "
                         f"{texels / 1e6:.2f} | {psnr:.1f} | {p999:.1f} |")
    with open(os.path.join(args.outdir, "speed_vs_error.md"), "w") as f:
        f.write("\n".join(lines) + "\n")

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for threshold in thresholds:
        ok = [r for r in rows if r[2] == threshold and r[6] is not None]
        left.plot([r[3] for r in ok], [r[6] for r in ok], "o-", label=f"threshold {threshold}")
        right.plot([r[5] * 3 / 2**20 for r in ok], [r[6] for r in ok], "o-", label=f"threshold {threshold}")
    left.set_xlabel("bake time (s)")
    right.set_xlabel("atlas memory, 8-bit RGB (MiB)")
    right.set_xscale("log")
    for ax in (left, right):
        ax.set_ylabel("PSNR (dB)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"{name}: error against time and texture memory")
    fig.tight_layout()
    fig.savefig(os.path.join(args.outdir, "speed_vs_error.png"), dpi=110)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
