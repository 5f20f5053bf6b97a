#!/usr/bin/env bash
# Regenerates docs/bounces.md's figures: the bounce sweep on hills at 64² (time, and
# error against the cpu `reference` with the same bounces, both bakers; about 30
# minutes on 2 cores, the four references most of it) into docs/bounces-sweep.csv and
# .svg, and canyon and village-summer without bounces (scenes/previews/NAME-bounces0.png)
# beside their previews as shipped, with two (benches/previews.sh).
# `hills256` is the issue's speed check: hills at 256², `normal`, bounces 0 and 1, both
# bakers side by side, three timed runs each, error against the cpu `reference` with the
# same bounces (about 30 minutes, the reference with one bounce most of it), into
# docs/bounces-hills256.csv and .svg (not part of `all`).
#   bash benches/bounces.sh [sweep|previews|hills256]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --bin lumel
B=target/release/lumel
what=${1:-all}
if [ "$what" = all ] || [ "$what" = sweep ]; then
  $B profile scenes/hills.ini --size 64 --sweep bounces=0,1,2,4 --backends gpu,cpu --runs 1 \
    --csv docs/bounces-sweep.csv --chart docs/bounces-sweep.svg
fi
if [ "$what" = hills256 ]; then
  $B profile scenes/hills.ini --size 256 --sweep bounces=0,1 --backends gpu,cpu --runs 3 \
    --csv docs/bounces-hills256.csv --chart docs/bounces-hills256.svg
fi
if [ "$what" = all ] || [ "$what" = previews ]; then
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  for n in canyon village-summer; do
    $B bake "scenes/$n.ini" --backend cpu --bounces 0 -o "$tmp/$n.exr" -q
    $B preview "scenes/$n.ini" --lightmap "$tmp/$n.exr" \
      -o "scenes/previews/$n-bounces0.png" --width 480 --height 300 -q
  done
fi
