#!/usr/bin/env bash
# Object lightmaps on forest (550 instances) at `normal`, both bakers, side by side in
# one run: the Vulkan bake without and with objects, the cpu bake with objects, their
# peak memory (GNU time), and each atlas's error against the cpu `reference` over the
# mapped texels (lumel compare counts the dilated padding too; the mapped-only figures
# come from tests/objects.rs's yard). docs/objects.md quotes the output.
#   bash benches/objects.sh              # SCENE=scenes/forest.ini REF=1
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${SCENE:-scenes/forest.ini}
REF=${REF:-1}
cargo build --release --quiet
L=target/release/lumel
out=$(mktemp -d)
run() { # name, then bake flags
  local name=$1; shift
  /usr/bin/time -f "%M" -o "$out/$name.mem" "$L" bake "$SCENE" -o "$out/$name.exr" --quiet --stats "$out/$name.json" "$@" >/dev/null
  python3 - "$out/$name.json" "$out/$name.mem" "$name" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); mem = int(open(sys.argv[2]).read().split()[-1])
o = s.get("objects") or {}
print(f"{sys.argv[3]:<24} {s['total_ms']:>10.0f} ms  peak {mem/1024:>7.0f} MiB  atlas {o.get('atlas')}  mapped {o.get('mapped_texels')}  fill {o.get('fill', 0):.2f}  unwrap {o.get('unwrap_ms', 0):.0f} ms")
PY
}
echo "scene $SCENE, $(nproc) cores, $(date -u +%F)"
run vulkan-terrain --backend vulkan --no-objects
run vulkan-objects --backend vulkan --objects
run cpu-objects --backend cpu --objects
if [ "$REF" = 1 ]; then
  run reference-objects --backend cpu --objects --quality reference
  for b in vulkan cpu; do
    echo "$b objects against reference (atlas, padding included):"
    "$L" compare "$out/reference-objects-objects.exr" "$out/$b-objects-objects.exr" | sed -n 2p
  done
fi
rm -rf "$out"
