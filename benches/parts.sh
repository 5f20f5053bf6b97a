#!/usr/bin/env bash
# Parts benchmark (README, "Baking on a cluster"): a SIZE² bake of SCENE as 1, 2, 4 and
# 8 parts (`--tiles N`), run two at a time as separate processes like a batch engine
# would; per N the total CPU seconds of all parts against the whole bake's (the
# overhead of splitting), and the slowest part's wall time against the mean and the
# fastest (balance).
#   bash benches/parts.sh [SCENE] [SIZE] [BACKEND]
set -euo pipefail
cd "$(dirname "$0")/.."
scene=${1:-scenes/hills.ini}; size=${2:-2048}; backend=${3:-cpu}
bin=target/release/lumel
[ -x "$bin" ] || cargo build --release --bin lumel
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cpu_of() { awk '{s += $1 + $2} END {printf "%.1f", s}' "$@"; }
echo "| parts | CPU s (all parts) | CPU / whole | slowest part s | mean part s | slowest / mean | slowest / fastest |"
echo "|---|---|---|---|---|---|---|"
whole_cpu=""
for n in 1 2 4 8; do
  rm -f "$tmp"/*.t "$tmp"/*.json
  seq 0 $((n - 1)) | xargs -P 2 -I{} sh -c \
    "/usr/bin/time -f '%U %S %e' -o $tmp/{}.t $bin bake $scene --backend $backend --size $size --quality normal --tiles $n --tile-index {} -o $tmp/p{}.exr -q --stats $tmp/{}.json > /dev/null"
  cpu=$(cpu_of "$tmp"/*.t)
  [ -z "$whole_cpu" ] && whole_cpu=$cpu
  # Ratios from the unrounded wall times (/usr/bin/time's 0.01 s).
  read -r slow mean by_mean by_fast < <(awk '{w[NR] = $3} END {m = 0; f = 1e30; s = 0; for (i in w) {s += w[i]; if (w[i] > m) m = w[i]; if (w[i] < f) f = w[i]} printf "%.1f %.1f %.2f %.2f\n", m, s / NR, m / (s / NR), m / f}' "$tmp"/*.t)
  echo "| $n | $cpu | $(awk "BEGIN {printf \"%.2f\", $cpu / $whole_cpu}") | $slow | $mean | $by_mean | $by_fast |"
done
