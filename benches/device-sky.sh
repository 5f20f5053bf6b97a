#!/usr/bin/env bash
# Regenerates docs/benchmarks.md's "The sky on the device" table: the cpu baker and
# the Vulkan baker side by side in one run, each bake's total ms (the median of RUNS)
# and its error against the stored cpu `reference` (mean / p99 |Δ| over all channels,
# `lumel compare`), with the Vulkan baker's `sky` phase; no bounces (canyon ships with two).
#   bash benches/device-sky.sh                 hills, canyon, terraces, jacksboro at 256²
#   QUALITIES="normal high" RUNS=2 SIZE=256 SCENES="hills canyon" bash benches/device-sky.sh
#   OLD=/path/to/an/older/lumel               adds that binary's Vulkan bake ("before")
# A size without a stored reference (tests/references/NAME.exr is 256²) prints no error.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=target/release/lumel
RUNS=${RUNS:-2}
SIZE=${SIZE:-256}
QUALITIES=${QUALITIES:-normal high}
SCENES=${SCENES:-hills canyon terraces jacksboro}
OLD=${OLD:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# One bake RUNS times: "median_ms mae p99 sky_ms".
measure() {
  local bin=$1 scene=$2 name=$3 q=$4 backend=$5
  local times=() sky=0
  for r in $(seq "$RUNS"); do
    "$bin" bake "$scene" --size "$SIZE" --quality "$q" --backend "$backend" --bounces 0 --format exr \
      -o "$tmp/$name.exr" --stats "$tmp/$name.json" -q >/dev/null 2>&1
    times+=("$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['total_ms'])" "$tmp/$name.json")")
    sky=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['phases_ms'].get('sky', 0))" "$tmp/$name.json")
  done
  local ref="tests/references/$(basename "$scene" .ini).exr" err="- -"
  if [ "$SIZE" = 256 ] && [ -f "$ref" ]; then
    err=$("$B" compare "$ref" "$tmp/$name.exr" | awk '$1 == "all" { print $2, $6 }')
  fi
  python3 -c "import statistics,sys; print(round(statistics.median(map(float, sys.argv[1:]))))" "${times[@]}" | tr -d '\n'
  echo " $err $(python3 -c "print(round($sky))")"
}
echo "| scene | quality | cpu ms (mae / p99) | Vulkan ms (mae / p99), sky phase | Vulkan / cpu |${OLD:+ Vulkan before ms (mae / p99) |}"
echo "|---|---|---|---|---|${OLD:+---|}"
for n in $SCENES; do
  s=scenes/$n.ini
  for q in $QUALITIES; do
    read -r cm cmae cp99 _ <<<"$(measure "$B" "$s" "$n-cpu-$q" "$q" cpu)"
    read -r vm vmae vp99 vsky <<<"$(measure "$B" "$s" "$n-vk-$q" "$q" vulkan)"
    row="| $n ${SIZE}² | $q | $cm ($cmae / $cp99) | $vm ($vmae / $vp99), sky $vsky | $(python3 -c "print(f'{$vm/$cm:.2f}')") |"
    if [ -n "$OLD" ]; then
      read -r om omae op99 _ <<<"$(measure "$OLD" "$s" "$n-old-$q" "$q" vulkan)"
      row="$row $om ($omae / $op99) |"
    fi
    echo "$row"
  done
done
