#!/usr/bin/env bash
# The README's "Quality and speed" table: every shipped scene at 256² lumels, the cpu
# baker at `reference`, then both bakers at draft, normal and high: bake time (total_ms
# of --stats, one run) and mean / p99 |Δ| against `reference`.
#   bash benches/quality.sh [SCENE.ini ...]   (default: every scene in scenes/)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=target/release/lumel
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
scenes=("$@")
[ ${#scenes[@]} -eq 0 ] && scenes=(scenes/*.ini)
echo "| scene | baker | quality | ms | mean abs diff | p99 abs diff |"
echo "|---|---|---|---|---|---|"
for s in "${scenes[@]}"; do
  n=$(basename "$s" .ini)
  $B bake "$s" --backend cpu --quality reference --size 256 --blur 0 -q -o "$T/ref.exr" --stats "$T/s.json" >/dev/null
  ms=$(python3 -c "import json;print(round(json.load(open('$T/s.json'))['total_ms']))")
  echo "| $n | cpu | reference | $ms | | |"
  for q in draft normal high; do
    for be in cpu vulkan; do
      $B bake "$s" --backend $be --quality $q --size 256 --blur 0 -q -o "$T/x.exr" --stats "$T/s.json" >/dev/null
      ms=$(python3 -c "import json;print(round(json.load(open('$T/s.json'))['total_ms']))")
      m=$($B compare "$T/ref.exr" "$T/x.exr" --json | python3 -c 'import json,sys;d=json.load(sys.stdin);print("%.4f | %.4f"%(d["mae"],d["p99"]))')
      echo "| $n | $be | $q | $ms | $m |"
    done
  done
done
