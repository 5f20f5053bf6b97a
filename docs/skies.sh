#!/usr/bin/env bash
# The pictures of docs/skies.md: `lumel sky` for turbidities 2, 4, 8 and suns at pitch
# 10, 30, 60 (yaw 0), 256 x 128, each as --preview PNG in docs/skies/ (the EXR maps are
# not kept).
#   bash docs/skies.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --bin lumel
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p docs/skies
for t in 2 4 8; do
  for p in 10 30 60; do
    target/release/lumel sky -o "$tmp/sky.exr" --preview "docs/skies/t$t-p$p.png" \
      --turbidity "$t" --pitch "$p" --yaw 0 --size 256
  done
done
