#!/usr/bin/env bash
# Regenerates docs/quality.md's figures on this machine:
#  1. `lumel profile SCENE --sweep quality=draft,normal,high` for every shipped scene at
#     256² (cpu reference once, then cpu / vulkan-gpu / vulkan-readback, medians of
#     RUNS runs): scenes/quality-NAME.csv and .svg, and the markdown table on stdout;
#  2. with PLAIN=1, the cpu's adaptive sampling against plain N×N supersampling on
#     hills and terraces: the smallest N whose mean and p99 |Δ| are both at most the
#     adaptive bake's, and the time ratio, side by side in one run.
#   bash benches/quality.sh [SCENE.ini ...]   RUNS=3 by default; every shipped scene
#   without arguments (the table then lists only the scenes given)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=target/release/lumel
RUNS=${RUNS:-3}
echo "| scene | backend | quality | median ms | mean abs diff | p99 abs diff | within bound |"
echo "|---|---|---|---|---|---|---|"
scenes=("$@")
[ ${#scenes[@]} -eq 0 ] && scenes=(scenes/*.ini)
for s in "${scenes[@]}"; do
  n=$(basename "$s" .ini)
  # The stored cpu `reference` (tests/references/make.sh; tests/quality.rs checks it
  # is today's) instead of baking it again, when there is one.
  ref=(); [ -f "tests/references/$n.exr" ] && ref=(--reference "tests/references/$n.exr")
  $B profile "$s" --size 256 --runs "$RUNS" --sweep quality=draft,normal,high "${ref[@]}" \
    --csv "scenes/quality-$n.csv" --chart "scenes/quality-$n.svg" >/dev/null 2>&1
  python3 - "scenes/quality-$n.csv" "$n" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
if float(rows[0].get('reference_ms') or 0) > 0:
    print(f"| {sys.argv[2]} | cpu | reference | {float(rows[0]['reference_ms']):.0f} | | | |")
for r in rows:
    print(f"| {sys.argv[2]} | {r['backend']} | {r['quality']} | {float(r['total_median_ms']):.0f} | {float(r['mae']):.4f} | {float(r['p99']):.4f} | {r['within_bound']} |")
PY
done
[ "${PLAIN:-0}" = 1 ] || exit 0
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
echo
echo "| scene | quality | adaptive ms | mae / p99 | plain N | plain ms | mae / p99 | plain / adaptive |"
echo "|---|---|---|---|---|---|---|---|"
ms() { python3 -c "import json;print(round(json.load(open('$T/s.json'))['total_ms']))"; }
err() { $B compare "$T/ref.exr" "$1" --json | python3 -c 'import json,sys;d=json.load(sys.stdin);print(d["mae"],d["p99"])'; }
for n in hills terraces; do
  s=scenes/$n.ini
  $B bake $s --backend cpu --quality reference --blur 0 -q -o "$T/ref.exr" >/dev/null
  for q in normal high; do
    $B bake $s --backend cpu --quality $q --blur 0 -q -o "$T/a.exr" --stats "$T/s.json" >/dev/null
    at=$(ms); read am ap <<<"$(err "$T/a.exr")"
    for N in 4 6 8 12 16 24 32 48; do
      $B bake $s --backend cpu --supersample $N --blur 0 -q -o "$T/p.exr" --stats "$T/s.json" >/dev/null
      pt=$(ms); read pm pp <<<"$(err "$T/p.exr")"
      if python3 -c "import sys;sys.exit(0 if $pm<=$am and $pp<=$ap else 1)"; then
        printf "| %s | %s | %s | %.4f / %.4f | %s | %s | %.4f / %.4f | %.1f× |\n" $n $q $at $am $ap $N $pt $pm $pp "$(python3 -c "print($pt/$at)")"
        break
      fi
    done
  done
done
