#!/usr/bin/env bash
# Regenerates docs/benchmarks.md's sweeps on this machine, each with `lumel profile
# --sweep` at today's defaults (`normal`, the quality's sky), medians of RUNS runs after
# a warm-up: scenes/profile-PARAM.csv and .svg, and a markdown table per sweep on stdout.
#   terrain: hills' heightmap replaced by generated N×N ones, 256² lumels (the 2007
#            study's Abbildung 6, and the readback bottleneck: both reductions);
#   meshes:  village's houses replaced by M trees and rocks, 512² (Abbildung 7);
#   lamps:   village-night's lamps replaced by L, 256²;
#   sun:     village-summer's path with T samples, 256².
#   RUNS=3 bash benches/sweeps.sh [terrain meshes lamps sun]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=target/release/lumel
RUNS=${RUNS:-3}
sweeps=("$@")
[ ${#sweeps[@]} -eq 0 ] && sweeps=(terrain meshes lamps sun)
for s in "${sweeps[@]}"; do
  case $s in
    terrain) args=(scenes/hills.ini --sweep terrain=64,128,256,512 --size 256) ;;
    meshes) args=(scenes/village.ini --sweep meshes=0,10,100,1000 --size 512 --backends gpu,cpu) ;;
    lamps) args=(scenes/village-night.ini --sweep lamps=1,10,100 --size 256) ;;
    sun) args=(scenes/village-summer.ini --sweep sun=12,48,96 --size 256) ;;
    *) echo "unknown sweep $s (terrain, meshes, lamps, sun)" >&2; exit 2 ;;
  esac
  $B profile "${args[@]}" --runs "$RUNS" --csv "scenes/profile-$s.csv" \
    --chart "scenes/profile-$s.svg" >/dev/null 2>&1
  echo
  echo "\`lumel profile ${args[*]} --runs $RUNS\` ($(date -u +%F), $(nproc) cores):"
  echo
  python3 - "scenes/profile-$s.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
f = lambda v: "–" if v in ("", None) else f"{float(v):,.0f}".replace(",", " ")
print(f"| {rows[0]['param']} | backend | total ms | prepare | render | transfer | evaluate | bytes read back | rays | mesh triangles |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['value']} | {r['backend']} | {f(r['total_median_ms'])} | {f(r['prepare_median_ms'])} | "
          f"{f(r['render_median_ms'])} | {f(r['transfer_median_ms'])} | {f(r['evaluate_median_ms'])} | "
          f"{f(r['bytes_read_back'])} | {f(r['rays'])} | {f(r['mesh_triangles'])} |")
by = {}
for r in rows:
    by.setdefault(r["value"], {})[r["backend"]] = float(r["total_median_ms"])
print()
for v, b in by.items():
    parts = []
    if "vulkan-gpu" in b and "vulkan-readback" in b:
        parts.append(f"readback/gpu {b['vulkan-readback'] / b['vulkan-gpu']:.2f}")
    if "vulkan-gpu" in b and "cpu" in b:
        parts.append(f"cpu/gpu {b['cpu'] / b['vulkan-gpu']:.2f}")
    print(f"- {rows[0]['param']} = {v}: " + ", ".join(parts))
PY
done
