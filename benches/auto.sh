#!/usr/bin/env bash
# `--backend auto`'s predictions against measured times, on this machine: every shipped
# scene (256², `normal`) and a generated 1024² scene, each baked by auto (its
# `--stats` "auto" record: the pick and both predictions), then by each baker forced;
# predicted / measured per baker, and whether auto picked the faster one.
#   bash benches/auto.sh [SCENE.ini ...]
#   FLAGS="--bounces 1" bash benches/auto.sh scenes/canyon.ini   # bake flags for all three
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=$PWD/target/release/lumel
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
scenes=("$@")
if [ ${#scenes[@]} -eq 0 ]; then
  scenes=(scenes/*.ini)
  $B generate -o "$T/g1024.png" --size 1024 --seed 9 --scene "$T/g1024.ini" >/dev/null
  scenes+=("$T/g1024.ini")
fi
echo "| scene | picked | cpu predicted / measured ms | vulkan predicted / measured ms | faster | auto right |"
echo "|---|---|---|---|---|---|"
for s in "${scenes[@]}"; do
  n=$(basename "$s" .ini)
  # shellcheck disable=SC2086 # FLAGS is a list of flags
  $B bake "$s" --allow-outside -q -o "$T/a.exr" --stats "$T/auto.json" ${FLAGS:-} >/dev/null 2>&1
  # shellcheck disable=SC2086
  $B bake "$s" --allow-outside -q -o "$T/c.exr" --backend cpu --stats "$T/cpu.json" ${FLAGS:-} >/dev/null
  # shellcheck disable=SC2086
  $B bake "$s" --allow-outside -q -o "$T/v.exr" --backend vulkan --stats "$T/vulkan.json" ${FLAGS:-} >/dev/null 2>&1 \
    || echo '{"total_ms": null}' > "$T/vulkan.json"
  python3 - "$n" "$T" <<'PY'
import json, sys
n, t = sys.argv[1], sys.argv[2]
a = json.load(open(f"{t}/auto.json"))["auto"] or {}
c, v = (json.load(open(f"{t}/{b}.json"))["total_ms"] for b in ("cpu", "vulkan"))
p = a.get("predicted_ms") or {}
f = lambda x: "—" if x is None else f"{x:.0f}"
r = lambda pr, m: "" if pr is None or not m else f" ({pr / m:.2f}×)"
faster = "cpu" if v is None or c <= v else "vulkan"
print(f"| {n} | {a.get('picked', '—')} | {f(p.get('cpu'))} / {f(c)}{r(p.get('cpu'), c)} | "
      f"{f(p.get('vulkan'))} / {f(v)}{r(p.get('vulkan'), v)} | {faster} | {'yes' if a.get('picked') == faster else 'no'} |")
PY
done
