#!/usr/bin/env bash
# GIS outputs (docs/gis.md, issue 21), side by side in one run on this machine:
#  1. the shipped DEM warped to UTM 17N at N×N pixels (gdalwarp, bilinear), lightmap
#     N×N (a value per DEM cell): lumel's sky-view factor and 21 June insolation, cpu
#     and vulkan at `normal`, median of RUNS runs, beside `gdaldem hillshade` and SAGA's
#     sky-view factor (`saga_cmd ta_lighting 3`, 64 directions, 10 km) of the same
#     raster; with REF=1 each lumel bake's mean / p99 |Δ| against the cpu `reference`
#     (insolation relative to its maximum) on a 256² window at the centre (the reference
#     of the whole map would take hours here); TIME=0 skips the timed bakes;
#  2. lumel's svf against SAGA's "Visible Sky" (the same GIS definition, in percent)
#     on that raster: mean and p99 difference, 20 cells in from the edge;
#  3. the README's pictures: scenes/previews/jacksboro-svf.png beside
#     jacksboro-hillshade.png, jacksboro-insolation-june.png and -december.png with the
#     colour scale printed below.
#   N=512 RUNS=3 REF=0 WARMUP=1 TIME=1 TOOLS=1 bash benches/gis.sh   (TOOLS=0: lumel's table only)      needs gdal-bin and saga (bash .ci/setup-tests)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=$PWD/target/release/lumel
N=${N:-2048}
RUNS=${RUNS:-3}
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
median() { sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
ms() { python3 -c "import json;print(round(json.load(open('$1'))['total_ms']))"; }
timed() { # WARMUP (default 1) + RUNS runs of "$@"; prints the median ms of the RUNS
  local t=() a w=${WARMUP:-1}
  for r in $(seq $((1 - w)) "$RUNS"); do
    a=$(date +%s%N); "$@" >/dev/null 2>&1
    [ "$r" -gt 0 ] && t+=($(( ($(date +%s%N) - a) / 1000000 )))
  done
  printf '%s\n' "${t[@]}" | median
}

gdalwarp -q -t_srs EPSG:32617 -ts "$N" "$N" -r bilinear scenes/jacksboro.tif "$T/dem.tif"
cat > "$T/svf.ini" <<EOF
[terrain]
heightmap = dem.tif
lightmapsize = ${N}x${N}
[bake]
output = svf
EOF
sed -e "s/^heightmap = .*/heightmap = dem.tif\nlightmapsize = ${N}x${N}/" -e 's/^lightmap = .*//' \
  -e 's/^\[light\]/[light]\nlatitude = 36.59/' scenes/jacksboro-insolation.ini > "$T/ins.ini"

echo "| ${N}×${N} UTM DEM, ${N}×${N} lumels | median ms of $RUNS | mean / p99 abs diff against the cpu reference |"
echo "|---|---|---|"
# REF=1: the cpu `reference` of a W×W window at the map's centre (`--region`), against
# the same window of each baker at `normal` (`--region` too: a part's lumels are the
# whole bake's, so the error is the timed bake's there); insolation relative to the
# scene's largest lumel (the whole cpu bake's). TIME=0 skips the timed whole bakes.
W=$(( N < 256 ? N : 256 )); U0=$(( (N - W) / 2 )); win="$U0,$U0,$W,$W"
for out in svf ins; do
  if [ "${REF:-0}" = 1 ]; then
    $B bake "$T/$out.ini" --backend cpu --quality reference -q --region "$win" -o "$T/$out-ref.exr" >/dev/null
  fi
  for backend in cpu vulkan; do
    t="not timed (TIME=0)"
    if [ "${TIME:-1}" = 1 ]; then
      t=$(timed $B bake "$T/$out.ini" --backend $backend --quality normal -q -o "$T/$out-$backend.tif")
    fi
    e="not measured (REF=0)"
    if [ "${REF:-0}" = 1 ]; then
      $B bake "$T/$out.ini" --backend $backend --quality normal -q --region "$win" -o "$T/$out-$backend-win.exr" >/dev/null
      unit=1
      if [ $out = ins ]; then # the scene's largest lumel, from the whole cpu bake
        [ -f "$T/ins-cpu.tif" ] || $B bake "$T/ins.ini" --backend cpu -q -o "$T/ins-cpu.tif" >/dev/null
        unit=$(gdalinfo -mm "$T/ins-cpu.tif" | sed -n 's/.*Computed Min\/Max=[-0-9.e+]*,\([-0-9.e+]*\).*/\1/p')
      fi
      e=$($B compare "$T/$out-ref.exr" "$T/$out-$backend-win.exr" --json | python3 -c "
import json, sys; m = json.load(sys.stdin); u = float('$unit')
print(f\"{m['mae'] / u:.4f} / {m['p99'] / u:.4f} ($W² window)\")")
    fi
    name=$([ $out = svf ] && echo "sky-view factor" || echo "insolation 21 June")
    echo "| lumel $backend $name, normal | $t | $e |"
  done
done
[ "${TOOLS:-1}" = 1 ] || exit 0
t=$(timed gdaldem hillshade -q "$T/dem.tif" "$T/hillshade.tif")
echo "| gdaldem hillshade | $t | (a lower bound on a GIS user's wait) |"
t=$(timed saga_cmd ta_lighting 3 -DEM "$T/dem.tif" -VISIBLE "$T/visible.sdat" -SVF "$T/saga-svf.sdat" -NDIRS 64 -RADIUS 10000)
echo "| SAGA ta_lighting 3, 64 directions, 10 km | $t | |"

echo
# SAGA's cells are the DEM's vertices; a lumel lies between four of them: their mean
# against the lumel, 20 cells in from the edge (as tests/saga.rs).
$B bake "$T/svf.ini" --backend cpu --quality high -q -o "$T/svf-high.tif" >/dev/null
gdal_translate -q -of AAIGrid "$T/visible.sdat" "$T/visible.asc"
gdal_translate -q -of AAIGrid -b 1 "$T/svf-high.tif" "$T/lumel.asc"
python3 - "$T/visible.asc" "$T/lumel.asc" "$N" <<'PY'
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
cols, vis = grid(sys.argv[1])
w, lm = grid(sys.argv[2])
h = len(lm) // w
d, s = [], []
for v in range(20, h - 20):
    for u in range(20, w - 20):
        q = sum(vis[j * cols + i] for i, j in ((u, v), (u + 1, v), (u, v + 1), (u + 1, v + 1))) / 400
        if q == q:
            d.append(abs(lm[v * w + u] - q)); s.append(lm[v * w + u] - q)
d.sort()
print(f"lumel cpu high svf against SAGA Visible Sky / 100 ({sys.argv[3]}² UTM DEM, interior): "
      f"mean |Δ| {sum(d) / len(d):.4f}, p99 {d[int(len(d) * 0.99)]:.4f}, mean signed {sum(s) / len(s):+.4f}")
PY

# Why lumel and SAGA differ, on ground whose answer is known: a V valley of 30° sides
# (33 × 1025 cells of 1 m, UTM), its floor's svf 1 − 2β/π = 0.667 (tests/gis.rs).
python3 - "$T/v.png" <<'PY'
import struct, sys, zlib
w, h = 33, 1025
raw = b"".join(b"\0" + b"".join(struct.pack(">H", round(abs(i - 16) / 16 * 65535)) for i in range(w)) for _ in range(h))
c = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
open(sys.argv[1], "wb").write(b"\x89PNG\r\n\x1a\n" + c(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)) + c(b"IDAT", zlib.compress(raw)) + c(b"IEND", b""))
PY
gdal_translate -q -ot Float32 -scale 0 65535 0 9.2376043 -a_srs EPSG:32617 -a_ullr 500000 4001025 500033 4000000 "$T/v.png" "$T/v.tif"
saga_cmd ta_lighting 3 -DEM "$T/v.tif" -VISIBLE "$T/v-vis.sdat" -NDIRS 64 -RADIUS 10000 >/dev/null 2>&1
printf '[terrain]\nheightmap = v.tif\nlightmapsize = 32x1024\n[bake]\noutput = svf\n' > "$T/v.ini"
$B bake "$T/v.ini" --backend cpu -q -o "$T/v-svf.tif" >/dev/null
saga=$(gdallocationinfo -valonly "$T/v-vis.sdat" 16 512)
lumel=$(python3 -c "print(($(gdallocationinfo -valonly "$T/v-svf.tif" 15 512) + $(gdallocationinfo -valonly "$T/v-svf.tif" 16 512)) / 2)")
echo "V valley floor (β = 30°): exact 0.6667 at the floor line, 0.6751 over the two floor lumels' patches; lumel cpu normal $lumel (those lumels), SAGA Visible Sky $saga %"

# Pictures of the shipped scenes (242×256 lumels).
mkdir -p scenes/previews
$B bake scenes/jacksboro-svf.ini --backend cpu -q -o "$T/jsvf.tif" >/dev/null
gdal_translate -q -ot Byte -scale 0.6 1 0 255 -of PNG "$T/jsvf.tif" scenes/previews/jacksboro-svf.png
gdalwarp -q -ts 242 256 -r average scenes/jacksboro.tif "$T/j256.tif"
gdaldem hillshade -q -s 111120 -of PNG "$T/j256.tif" scenes/previews/jacksboro-hillshade.png
cat > "$T/ramp.txt" <<'EOF'
0 0 0 0
2000 40 20 90
4000 170 40 60
6000 250 150 20
8000 255 255 200
EOF
for day in 172:june 355:december; do
  sed "s/^day = .*/day = ${day%%:*}/" scenes/jacksboro-insolation.ini > "scenes/.gis-$$.ini"
  $B bake "scenes/.gis-$$.ini" --backend cpu -q -o "$T/ins-${day#*:}.tif" >/dev/null; rm -f "scenes/.gis-$$.ini"
  gdaldem color-relief -q -of PNG "$T/ins-${day#*:}.tif" "$T/ramp.txt" "scenes/previews/jacksboro-insolation-${day#*:}.png"
  rm -f scenes/previews/*.aux.xml
  gdalinfo -stats "$T/ins-${day#*:}.tif" | sed -n "s/.*Minimum=\([0-9.]*\), Maximum=\([0-9.]*\), Mean=\([0-9.]*\).*/${day#*:}: min \1, max \2, mean \3 Wh\/m²/p"
done
echo "colour scale (Wh/m²): 0 black, 2000 violet, 4000 red, 6000 orange, 8000 pale yellow"
