#!/usr/bin/env bash
# The paper-scale benchmark of issue 11: `scripts/bench.sh [TRIANGLES...]` generates a cabin of
# each size (default 300000 1000000 3000000), bakes it end to end (VRML97 and glTF) with our
# charts and again with `--charts xatlas`, and prints a Markdown table: wall seconds per stage
# (report.json's timings_s), the whole run's wall and CPU seconds and peak resident memory
# (GNU time, then report.json's peak_rss_bytes: the two agree), charts, atlases, triangles out
# and PSNR. The xatlas rows' chart stage is xatlas's ComputeCharts (segmentation and
# parametrisation, not its packer) on the mesh: the last column of our rows is our whole bake
# over it, the two measured side by side in one run.
#
# Environment: ATLASES (default 50), ATLAS_SIZE (2048), CHARTS (the chart methods, default
# "planar xatlas"), BENCH_DIR (where cabins and bakes go, default /tmp/lumatlas-bench; cabins
# are kept and reused until the binary changes). The default sizes took 9 minutes on 2 cores
# (one of them shared), generating the 1M and 3M cabins included; `scripts/bench.sh 300000`
# about one.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -gt 0 ] || set -- 300000 1000000 3000000
atlases="${ATLASES:-50}"
atlas_size="${ATLAS_SIZE:-2048}"
methods="${CHARTS:-planar xatlas}"
dir="${BENCH_DIR:-/tmp/lumatlas-bench}"
[ -x /usr/bin/time ] || { echo "bench.sh needs GNU time (/usr/bin/time: apt-get install time)" >&2; exit 1; }
mkdir -p "$dir"
cargo build --release --quiet
bin="$PWD/target/release/lumatlas"
rows="$dir/rows.tsv"
: > "$rows"
for triangles in "$@"; do
  cabin="$dir/cabin_$triangles.glb"
  if [ ! -s "$cabin" ] || [ "$bin" -nt "$cabin" ]; then
    "$bin" sample cabin --triangles "$triangles" -o "$cabin" >&2
  fi
  for method in $methods; do
    out="$dir/out_${triangles}_$method"
    echo "== $triangles triangles, --charts $method" >&2
    status=0
    /usr/bin/time -f "%e %U %S %M" -o "$dir/time.txt" "$bin" bake "$cabin" -o "$out" --force \
      --atlases "$atlases" --atlas-size "$atlas_size" --charts "$method" -v || status=$?
    printf '%s\t%s\t%s\t%s\t%s\n' "$triangles" "$method" "$status" "$out" "$(tail -1 "$dir/time.txt")" >> "$rows"
  done
done
cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
echo
echo "$(nproc) cores ($cpu), lumatlas $(git rev-parse --short HEAD), --atlases $atlases --atlas-size $atlas_size"
echo
python3 - "$rows" <<'EOF'
import json, sys

stages = ["load", "charts", "tonemap", "chart_textures", "compress", "group_and_pack",
          "output_mesh", "bake", "error", "write"]
head = ["triangles", "charts by"] + stages + ["wall s", "CPU s", "peak RSS MB",
        "report peak MB", "charts", "atlases", "triangles out", "PSNR dB",
        "wall / xatlas charts"]
print("| " + " | ".join(head) + " |")
print("|" + "|".join(["---"] * 2 + ["---:"] * (len(head) - 2)) + "|")
rows = [line.rstrip("\n").split("\t") for line in open(sys.argv[1])]
# xatlas's chart stage per mesh, for the ratio.
unwrap = {}
reports = {}
for triangles, method, status, out, times in rows:
    if status == "0":
        reports[(triangles, method)] = json.load(open(f"{out}/report.json"))
        if method == "xatlas":
            unwrap[triangles] = reports[(triangles, method)]["timings_s"]["charts"]
for triangles, method, status, out, times in rows:
    wall, user, system, rss_kb = times.split()
    if status != "0":
        print(f"| {int(triangles):,} | {method} | failed with exit {status} |")
        continue
    r = reports[(triangles, method)]
    t = r["timings_s"]
    ratio = (f"{float(wall) / unwrap[triangles]:.2f}"
             if method != "xatlas" and triangles in unwrap else "")
    cells = [f"{int(triangles):,}", method] + [f"{t.get(s, 0):.2f}" for s in stages] + [
        f"{float(wall):.1f}", f"{float(user) + float(system):.1f}",
        f"{int(rss_kb) / 1024:.0f}", f"{r['peak_rss_bytes'] / 2**20:.0f}",
        f"{r['charts']:,}", f"{len(r['atlases'])}",
        f"{r['triangles_out']:,}", f"{r['error']['psnr']:.1f}", ratio]
    print("| " + " | ".join(cells) + " |")
EOF
