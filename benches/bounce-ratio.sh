#!/usr/bin/env bash
# What one bounce costs each baker against its own bake without, timed side by side:
# hills at 256² (or SCENE), `normal` (or QUALITY), bounces 0 and 1 alternating (0, 1,
# 0, 1, …) RUNS times per baker (BACKENDS, default "vulkan cpu"), so that this VM's
# drift falls on both alike; prints each run's total_ms and the medians and their
# ratio (docs/bounces.md, "Accuracy and speed"). The error of the same bakes against
# the cpu `reference` is `bash benches/bounces.sh hills256`'s.
#   RUNS=3 [QUALITY=high] [BACKENDS=cpu] bash benches/bounce-ratio.sh [SCENE]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --bin lumel
B=target/release/lumel
scene=${1:-scenes/hills.ini}
runs=${RUNS:-3}
quality=${QUALITY:-normal}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
for backend in ${BACKENDS:-vulkan cpu}; do
  : > "$tmp/0"; : > "$tmp/1"
  for r in $(seq "$runs"); do
    for n in 0 1; do
      $B bake "$scene" --backend "$backend" --quality "$quality" --bounces "$n" --blur 0 \
        -o "$tmp/out.exr" -q --stats "$tmp/s.json"
      ms=$(python3 -c "import json; print(round(json.load(open('$tmp/s.json'))['total_ms']))")
      echo "$backend bounces=$n run $r: $ms ms"
      echo "$ms" >> "$tmp/$n"
    done
  done
  m0=$(median < "$tmp/0"); m1=$(median < "$tmp/1")
  echo "$backend: median $m0 ms without, $m1 ms with one bounce: $(python3 -c "print(f'{$m1 / $m0:.2f}')")x"
done
