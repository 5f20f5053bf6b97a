#!/usr/bin/env bash
# Regenerates the README's scene pictures: for every shipped scene (but the GIS maps of
# benches/gis.sh), its lightmap baked
# with the defaults (auto, normal; 256 along the longer side) and its lit, textured
# preview (material × lightmap), into scenes/previews/NAME-lightmap.png and NAME.png.
#   bash benches/previews.sh [SCENE.ini ...]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --bin lumel
B=target/release/lumel
mkdir -p scenes/previews
scenes=("$@")
[ ${#scenes[@]} -eq 0 ] && scenes=(scenes/*.ini)
for s in "${scenes[@]}"; do
  n=$(basename "$s" .ini)
  # GIS outputs (svf, insolation) are maps, not lightmaps: benches/gis.sh draws them.
  grep -qE '^output *= *(svf|insolation)' "$s" && continue
  $B bake "$s" -o "scenes/previews/$n-lightmap.png" -q
  $B preview "$s" --lightmap "scenes/previews/$n-lightmap.png" \
    -o "scenes/previews/$n.png" --width 480 --height 300 -q
  echo "$n: scenes/previews/$n.png, scenes/previews/$n-lightmap.png"
done
