#!/usr/bin/env bash
# Solar radiation (docs/gis.md, SPEC §11) beside GRASS r.sun on the same machine and rasters,
# one run each, side by side: the shipped DEM warped to UTM 16 N at 80 m (387×408 cells, SIZES=80m) and to
# 1024² (gdalwarp -ts), one day (21 June) and one year (365 days), 15-minute steps, Linke
# turbidity 3.0, albedo 0.2. lumel: the cpu at `normal`, a lumel a DEM cell; r.sun:
# nprocs=2, its shadows on. r.sun has no period: its year is 365 runs (RSUN_YEAR=1 runs
# them; without it the year is 365 × its day, marked "365 × day"). lumel's error at
# `normal` is tests/radiation.rs's against the cpu `reference` (radiation is not baked in
# parts yet, so a window of the reference cannot be baked here). PICTURES=1 writes the
# docs/gis.md pictures (scenes/previews/jacksboro-radiation-{year,june}.png).
#   SIZES="80m 1024x1024" RSUN_YEAR=0 PICTURES=0 bash benches/radiation.sh
# needs gdal-bin and grass-core (bash .ci/setup-tests)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=$PWD/target/release/lumel
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
now() { date +%s%N; }
secs() { python3 -c "print(f'{($2 - $1) / 1e9:.1f}')"; }

if [ "${PICTURES:-0}" = 1 ]; then
  for s in year june; do
    $B bake scenes/jacksboro-radiation-$s.ini -q -o "$T/$s.tif"
    div=$([ $s = year ] && echo 1 || echo 10)
    python3 - "$div" > "$T/ramp.txt" <<'PY'
import sys
d = float(sys.argv[1])
for v, c in [(0, "0 0 0"), (1e6, "128 0 160"), (1.6e6, "220 30 30"), (2e6, "250 150 0"), (2.4e6, "255 255 190")]:
    print(v / d, c)
PY
    gdaldem color-relief -q -b 1 "$T/$s.tif" "$T/ramp.txt" -of PNG "scenes/previews/jacksboro-radiation-$s.png"
  done
  echo "wrote scenes/previews/jacksboro-radiation-{year,june}.png"
fi

echo "| raster | lumel cpu day s | lumel cpu year s | year / day | r.sun day s | r.sun year s | r.sun year / lumel year | lumel error (global) |"
echo "|---|---|---|---|---|---|---|---|"
for size in ${SIZES:-80m 1024x1024}; do
  if [ "$size" = 80m ]; then res=(-tr 80 80); else res=(-ts "${size%x*}" "${size#*x}"); fi
  gdalwarp -q -overwrite -t_srs EPSG:32616 "${res[@]}" -r bilinear -dstnodata -9999 scenes/jacksboro.tif "$T/dem.tif"
  read -r cols rows < <(gdalinfo "$T/dem.tif" | sed -n 's/^Size is \([0-9]*\), \([0-9]*\)/\1 \2/p')
  xs=$(gdalinfo "$T/dem.tif" | sed -n 's/^Pixel Size = (\([0-9.]*\),.*/\1/p')
  ys=$(gdalinfo "$T/dem.tif" | sed -n 's/^Pixel Size = ([0-9.]*,-\{0,1\}\([0-9.]*\))/\1/p')
  w=$((cols - 1)); h=$((rows - 1))
  sx=$(python3 -c "print($w * $xs)"); sz=$(python3 -c "print($h * $ys)")
  for period in "day = 172" "days = 1-365"; do
    name=$([ "$period" = "day = 172" ] && echo day || echo year)
    printf '[terrain]\nsize = %s, %s\nheightmap = dem.tif\nnodata = fill\nlightmapsize = %sx%s\n[light]\ntype = 4\nlatitude = 36.59\n%s\nstep = 15\nlinke = 3.0\n[bake]\noutput = radiation\n' \
      "$sx" "$sz" "$w" "$h" "$period" > "$T/$name.ini"
  done
  a=$(now); $B bake "$T/day.ini" --backend cpu --quality normal -q -o "$T/day.tif" >/dev/null; b=$(now)
  $B bake "$T/year.ini" --backend cpu --quality normal -q -o "$T/year.tif" >/dev/null; c=$(now)
  lday=$(secs "$a" "$b"); lyear=$(secs "$b" "$c")
  err="normal's bound (tests/radiation.rs: 0.0005 / 0.0025 on the DEM)"
  cat > "$T/rsun.sh" <<RSUN
set -e
cd $T
r.in.gdal input=dem.tif output=dem --q
g.region raster=dem
r.slope.aspect elevation=dem slope=slope aspect=aspect --q
a=\$(date +%s%N)
r.sun elevation=dem slope=slope aspect=aspect day=172 step=0.25 linke_value=3.0 albedo_value=0.2 glob_rad=g nprocs=2 --q --o
b=\$(date +%s%N)
echo "RSUN_DAY \$a \$b"
if [ "${RSUN_YEAR:-0}" = 1 ]; then
  for d in \$(seq 1 365); do r.sun elevation=dem slope=slope aspect=aspect day=\$d step=0.25 linke_value=3.0 albedo_value=0.2 glob_rad=g\$d nprocs=2 --q; done
  c=\$(date +%s%N); echo "RSUN_YEAR \$b \$c"
fi
RSUN
  out=$(grass --tmp-location EPSG:32616 --exec bash "$T/rsun.sh" 2>/dev/null)
  rday=$(echo "$out" | awk '/^RSUN_DAY/ {printf "%.1f", ($3 - $2) / 1e9}')
  if [ "${RSUN_YEAR:-0}" = 1 ]; then
    ryear=$(echo "$out" | awk '/^RSUN_YEAR/ {printf "%.0f", ($3 - $2) / 1e9}')
  else
    ryear="$(python3 -c "print(round(365 * $rday))") (365 × day)"
  fi
  ratio=$(python3 -c "print(f'{$lyear / $lday:.2f}')")
  vs=$(python3 -c "print(f'{float(\"${ryear%% *}\") / $lyear:.0f}×')")
  echo "| ${cols}×${rows} | $lday | $lyear | $ratio | $rday | $ryear | $vs | $err |"
done
