#!/usr/bin/env bash
# The cost of keeping the quality promise against the converged sky (issue 23), side
# by side in one run on this machine:
#  1. every shipped scene at 256² (or the scenes given), cpu and vulkan-gpu, draft /
#     normal / high: time (median of RUNS runs after a warm-up) and mean / p99 |Δ|
#     against one converged `reference` bake per scene, "before" = the fixed set of
#     K = 32 (`--sky-samples 32`, the default until 2026-12-16) and "after" = the
#     quality's own sky (written to scenes/quality-SCENE.csv and .svg);
#  2. the shipped DEM warped to UTM (80 m, gdalwarp) under ambient light only: lumel
#     cpu at normal and high against SAGA GIS's Sky View Factor (64 sectors, 10 km),
#     time and error against lumel's reference of the same raster.
#   bash benches/sky.sh [SCENE.ini ...]     RUNS=3 by default; DEM_ONLY=1: part 2 alone; needs saga and gdal-bin
#   for part 2 (bash .ci/setup-tests)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=$PWD/target/release/lumel
RUNS=${RUNS:-3}
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
scenes=("$@")
[ ${#scenes[@]} -eq 0 ] && scenes=(scenes/*.ini)
echo "| scene | backend | quality | before ms | before mae / p99 | after ms | after mae / p99 | after / before time |"
echo "|---|---|---|---|---|---|---|---|"
[ "${DEM_ONLY:-0}" = 1 ] && scenes=()
for s in "${scenes[@]}"; do
  n=$(basename "$s" .ini)
  $B bake "$s" --backend cpu --quality reference --size 256 --blur 0 -q -o "$T/$n-ref.exr" >/dev/null
  for sky in before after; do
    flags=(); [ $sky = before ] && flags=(--sky-samples 32)
    $B profile "$s" --size 256 --runs "$RUNS" --backends cpu,gpu --sweep quality=draft,normal,high \
      --reference "$T/$n-ref.exr" "${flags[@]}" --csv "$T/$n-$sky.csv" --chart "$T/$n-$sky.svg" >/dev/null 2>&1
  done
  # The quality's own sky is what ships: its sweep is the scene's quality chart.
  cp "$T/$n-after.csv" "scenes/quality-$n.csv"
  cp "$T/$n-after.svg" "scenes/quality-$n.svg"
  python3 - "$T/$n-before.csv" "$T/$n-after.csv" "$n" <<'PY'
import csv, sys
before = {(r['backend'], r['quality']): r for r in csv.DictReader(open(sys.argv[1]))}
for r in csv.DictReader(open(sys.argv[2])):
    b = before[(r['backend'], r['quality'])]
    tb, ta = float(b['total_median_ms']), float(r['total_median_ms'])
    print(f"| {sys.argv[3]} | {r['backend']} | {r['quality']} | {tb:.0f} | {float(b['mae']):.4f} / {float(b['p99']):.4f} "
          f"| {ta:.0f} | {float(r['mae']):.4f} / {float(r['p99']):.4f} | {ta / tb:.2f} |")
PY
done
command -v saga_cmd >/dev/null && command -v gdalwarp >/dev/null || { echo "(no saga/gdal: part 2 skipped)"; exit 0; }
echo
gdalwarp -q -t_srs EPSG:32616 -tr 80 80 -r bilinear -dstnodata -9999 scenes/jacksboro.tif "$T/utm.tif"
read -r W H < <(gdalinfo "$T/utm.tif" | sed -n 's/^Size is \([0-9]*\), \([0-9]*\)/\1 \2/p')
printf '[terrain]\nsize = %d, %d\nheightmap = utm.tif\nnodata = fill\nlightmapsize = %dx%d\n[light]\ntype = 1\n' \
  $(((W - 1) * 80)) $(((H - 1) * 80)) $((W - 1)) $((H - 1)) > "$T/utm.ini"
ms() { python3 -c "import json;print(round(json.load(open('$1'))['total_ms']))"; }
$B bake "$T/utm.ini" --backend cpu --quality reference -q -o "$T/utm-ref.exr" >/dev/null
echo "| ${W}×${H} UTM DEM, ambient only | median ms of $RUNS | mean / p99 abs diff against lumel reference |"
echo "|---|---|---|"
for q in normal high; do
  t=()
  for r in $(seq 0 "$RUNS"); do
    $B bake "$T/utm.ini" --backend cpu --quality $q -q -o "$T/utm-$q.exr" --stats "$T/s.json" >/dev/null
    [ "$r" -gt 0 ] && t+=("$(ms "$T/s.json")")
  done
  med=$(printf '%s\n' "${t[@]}" | sort -n | sed -n "$(( (${#t[@]} + 1) / 2 ))p")
  e=$($B compare "$T/utm-ref.exr" "$T/utm-$q.exr" --json | python3 -c 'import json,sys;d=json.load(sys.stdin);print("%.4f / %.4f" % (d["mae"], d["p99"]))')
  echo "| lumel cpu $q | $med | $e |"
done
t=()
for r in $(seq 0 "$RUNS"); do
  a=$(date +%s%N)
  saga_cmd ta_lighting 3 -DEM "$T/utm.tif" -SVF "$T/svf.sdat" -NDIRS 64 -RADIUS 10000 >/dev/null 2>&1
  [ "$r" -gt 0 ] && t+=($(( ($(date +%s%N) - a) / 1000000 )))
done
med=$(printf '%s\n' "${t[@]}" | sort -n | sed -n "$(( (${#t[@]} + 1) / 2 ))p")
$B bake "$T/utm.ini" --backend cpu --quality reference -q -o "$T/utm-ref.tif" >/dev/null
gdal_translate -q -of AAIGrid "$T/svf.sdat" "$T/svf.asc"
gdal_translate -q -of AAIGrid -b 1 "$T/utm-ref.tif" "$T/ref.asc"
# SAGA's cells are the DEM's vertices; a lumel lies between four of them: the mean of
# the four against the lumel, 20 cells in from the edge (as tests/saga.rs).
e=$(python3 - "$T/svf.asc" "$T/ref.asc" <<'PY'
import sys
def grid(p):
    head, vals = {}, []
    for line in open(p):
        f = line.split()
        if f and f[0][0].isalpha():
            head[f[0].lower()] = f[1]
        else:
            vals += [float(v) for v in f]
    nd = float(head.get("nodata_value", "nan"))
    return int(head["ncols"]), [v if v != nd else float("nan") for v in vals]
cols, svf = grid(sys.argv[1])
w, ref = grid(sys.argv[2])
h = len(ref) // w
d = []
for v in range(20, h - 20):
    for u in range(20, w - 20):
        s = sum(svf[j * cols + i] for i, j in ((u, v), (u + 1, v), (u, v + 1), (u + 1, v + 1))) / 4
        if s == s:
            d.append(abs(ref[v * w + u] - s))
d.sort()
print(f"{sum(d) / len(d):.4f} / {d[int(len(d) * 0.99)]:.4f}")
PY
)
echo "| SAGA Sky View Factor, 64 sectors | $med | $e (interior, 20 cells from the edge) |"
