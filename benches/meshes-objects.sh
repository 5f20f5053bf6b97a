#!/usr/bin/env bash
# Abbildung 7 with objects (docs/objects.md "Mesh count"): bake time against the number
# of scattered meshes (trees and rocks), both bakers, with object lightmaps on (the
# village as shipped, `objects = yes`) and off (the same scene with `objects = no`),
# side by side in one run: `lumel profile --sweep meshes` at 256², `normal`, medians of
# RUNS runs; scenes/profile-meshes-objects.csv/.svg and -no-objects.csv/.svg, and a
# markdown table on stdout.
#   RUNS=1 MESHES=0,10,100,300 bash benches/meshes-objects.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=target/release/lumel
RUNS=${RUNS:-1}
MESHES=${MESHES:-0,10,100,300}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The scene without objects, its files named by absolute paths.
dir=$(pwd)/scenes
sed -e "s|^objects = yes|objects = no|" \
    -e "s#^\(heightmap\|material\|file\) = \(.*\)#\1 = $dir/\2#" scenes/village.ini >"$tmp/village-no-objects.ini"
for v in objects no-objects; do
  scene=(scenes/village.ini)
  [ $v = no-objects ] && scene=("$tmp/village-no-objects.ini" --allow-outside)
  $B profile "${scene[@]}" --sweep "meshes=$MESHES" --size 256 --backends gpu,cpu --runs "$RUNS" \
    --csv "scenes/profile-meshes-$v.csv" --chart "scenes/profile-meshes-$v.svg" >/dev/null \
    2>"$tmp/$v.log" || { cat "$tmp/$v.log" >&2; exit 1; }
done
echo "\`RUNS=$RUNS MESHES=$MESHES bash benches/meshes-objects.sh\` ($(date -u +%F), $(nproc) cores):"
echo
python3 - scenes/profile-meshes-objects.csv scenes/profile-meshes-no-objects.csv <<'PY'
import csv, sys
on, off = (list(csv.DictReader(open(p))) for p in sys.argv[1:3])
t = lambda rows: {(r["value"], r["backend"]): float(r["total_median_ms"]) for r in rows}
a, b = t(on), t(off)
print("| meshes | Vulkan off ms | Vulkan on ms | on/off | cpu off ms | cpu on ms | on/off |")
print("|---|---|---|---|---|---|---|")
for m in dict.fromkeys(r["value"] for r in on):
    g0, g1 = b[(m, "vulkan-gpu")], a[(m, "vulkan-gpu")]
    c0, c1 = b[(m, "cpu")], a[(m, "cpu")]
    print(f"| {m} | {g0:.0f} | {g1:.0f} | {g1 / g0:.2f} | {c0:.0f} | {c1:.0f} | {c1 / c0:.2f} |")
PY
