#!/usr/bin/env python3
"""Bake a scene over a grid of budgets with each method; tabulate and plot error against texture
memory and against time.

Usage: scripts/speed_vs_error.py SCENE.glb OUTDIR [--quick] [--reuse]
Methods: `default` (the error-driven allocation and the shape packer), `paper` (`--allocation
paper --packer rect`: the paper's rule, MaxRects), `xatlas` (`--charts xatlas --packer xatlas`:
the xatlas backend, xatlas's charts, parametrisation and packer around our allocation and
baking). Writes OUTDIR/speed_vs_error.md (a Markdown table) and OUTDIR/speed_vs_error.png, and
leaves each bake in OUTDIR/runs/ with its wall time in run.json; `--reuse` takes the bakes
already there (a method added later then costs only its own bakes). Run with the Python
of scripts/python_env.sh (matplotlib)."""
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
BUDGETS = [(1, 512), (1, 1024), (1, 2048), (4, 1024), (4, 2048), (16, 2048)]
QUICK_BUDGETS = [(1, 512), (1, 2048), (4, 1024)]
METHODS = {
    "default": [],
    "paper": ["--allocation", "paper", "--packer", "rect"],
    "xatlas": ["--charts", "xatlas", "--packer", "xatlas"],
}


def bake(binary, scene, out, atlases, size, flags):
    start = time.perf_counter()
    result = subprocess.run(
        [binary, "bake", scene, "-o", out, "--force", "--atlases", str(atlases), "--atlas-size", str(size)]
        + flags,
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
    parser.add_argument("--quick", action="store_true", help=f"budgets {QUICK_BUDGETS} only")
    parser.add_argument("--reuse", action="store_true",
                        help="keep the bakes OUTDIR/runs already holds (report.json and run.json)")
    args = parser.parse_args()
    binary = os.path.join(ROOT, "target", "release", "lumatlas")
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    os.makedirs(args.outdir, exist_ok=True)
    budgets = QUICK_BUDGETS if args.quick else BUDGETS
    rows = []
    for atlases, size in budgets:
        for method, flags in METHODS.items():
            out = os.path.join(args.outdir, "runs", f"{atlases}x{size}_{method}")
            kept = os.path.join(out, "run.json")
            if args.reuse and os.path.exists(kept):
                with open(kept) as f:
                    seconds = json.load(f)["seconds"]
                with open(os.path.join(out, "report.json")) as f:
                    report, error = json.load(f), ""
            else:
                report, seconds, error = bake(binary, args.scene, out, atlases, size, flags)
                if report is not None:
                    with open(kept, "w") as f:
                        json.dump({"seconds": seconds, "flags": flags}, f)
            if report is None:
                print(f"{atlases}x{size} {method}: failed: {error}", file=sys.stderr)
                rows.append(dict(atlases=atlases, size=size, method=method, seconds=seconds,
                                 error=error))
                continue
            texels = sum(a["width"] * a["height"] for a in report["atlases"])
            useful = [a["useful"] for a in report["atlases"]]
            e = report["error"]
            rows.append(dict(atlases=atlases, size=size, method=method, seconds=seconds,
                             rss=report["peak_rss_bytes"], texels=texels, psnr=e["psnr"],
                             p999=e["p999"], used=len(useful),
                             useful=min(useful[:-1]) if len(useful) > 1 else useful[0]))
            print(f"{atlases}x{size} {method}: {seconds:.1f} s, {texels / 1e6:.2f} Mtexels, "
                  f"PSNR {e['psnr']:.2f} dB, p99.9 {e['p999']:.1f}", file=sys.stderr)

    name = os.path.basename(args.scene)
    lines = [f"Scene `{name}`; `lumatlas bake` with `--atlases N --atlas-size S` and the method's "
             "flags, other options at their defaults. Time is the whole run (wall clock); "
             "`useful` is the lowest covered share of any atlas but the last.", "",
             "| atlases × size | method | time (s) | peak RSS (MB) | atlases used | atlas texels (M) "
             "| useful | PSNR (dB) | p99.9 (levels) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        head = f"| {r['atlases']} × {r['size']} | {r['method']} | {r['seconds']:.1f} |"
        if "psnr" not in r:
            lines.append(head + " — | — | — | — | fails | — |")
        else:
            lines.append(head + f" {r['rss'] / 1e6:.0f} | {r['used']} | {r['texels'] / 1e6:.2f} | "
                         f"{r['useful']:.2f} | {r['psnr']:.2f} | {r['p999']:.1f} |")
    with open(os.path.join(args.outdir, "speed_vs_error.md"), "w") as f:
        f.write("\n".join(lines) + "\n")

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for method in METHODS:
        ok = [r for r in rows if r["method"] == method and "psnr" in r]
        left.plot([r["texels"] * 3 / 2**20 for r in ok], [r["psnr"] for r in ok], "o-",
                  label=method)
        right.plot([r["seconds"] for r in ok], [r["psnr"] for r in ok], "o-", label=method)
    left.set_xlabel("atlas memory, 8-bit RGB (MiB)")
    left.set_xscale("log")
    right.set_xlabel("bake time (s)")
    for ax in (left, right):
        ax.set_ylabel("PSNR (dB)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"{name}: error against texture memory and time")
    fig.tight_layout()
    fig.savefig(os.path.join(args.outdir, "speed_vs_error.png"), dpi=110)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
