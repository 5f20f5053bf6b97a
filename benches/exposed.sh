#!/usr/bin/env bash
# What SPEC §2's exposed mean costs (issue 43): the village and the forest with objects,
# both bakers at `normal`, this build beside an older one (OLD=path/to/lumel, e.g. a
# build of be0de10, before the exposed mean), runs alternated, medians of RUNS, side by
# side in one run: total ms, the `prepare` phase (where the exposed shares are
# classified and the texels divided), the atlas's mapped texels and covered lumels.
# OLD_ROOT: the older checkout whose scenes/ the older binary bakes (its scene files,
# which may lack keys this build added, such as `crease`); default this one.
#   OLD=/tmp/old/lumel bash benches/exposed.sh            # RUNS=3 SCENES="village forest"
#   OLD=/tmp/before-tgt/release/lumel OLD_ROOT=/tmp/before bash benches/exposed.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
NEW=target/release/lumel
OLD=${OLD:?set OLD to an older lumel binary}
OLD_ROOT=${OLD_ROOT:-.}
RUNS=${RUNS:-3}
SCENES=${SCENES:-village forest}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "$(nproc) cores, $(date -u +%F), $RUNS runs alternated, medians"
printf "%-9s %-7s %10s %10s %8s %10s %10s %8s\n" scene backend old_ms new_ms ratio old_prep new_prep texels
for scene in $SCENES; do
  for backend in cpu vulkan; do
    for i in $(seq "$RUNS"); do
      for which in old new; do
        bin=$OLD; root=$OLD_ROOT
        [ "$which" = new ] && bin=$PWD/$NEW && root=.
        (cd "$root" && "$bin" bake "scenes/$scene.ini" --backend "$backend" --objects -o "$out/$which.exr" --quiet \
          --stats "$out/$scene-$backend-$which-$i.json" > /dev/null)
      done
    done
    python3 - "$out" "$scene" "$backend" "$RUNS" <<'PY'
import json, statistics, sys
out, scene, backend, runs = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
def load(w):
    return [json.load(open(f"{out}/{scene}-{backend}-{w}-{i}.json")) for i in range(1, runs + 1)]
o, n = load("old"), load("new")
med = lambda xs, f: statistics.median(f(x) for x in xs)
om, nm = med(o, lambda s: s["total_ms"]), med(n, lambda s: s["total_ms"])
op, np_ = med(o, lambda s: s["phases_ms"]["prepare"]), med(n, lambda s: s["phases_ms"]["prepare"])
tex = n[0]["objects"]["mapped_texels"], o[0]["objects"]["mapped_texels"]
area = lambda s: s["objects"]["atlas"][0] * s["objects"]["atlas"][1]
print(f"{scene:<9} {backend:<7} {om:>10.0f} {nm:>10.0f} {nm/om:>8.2f} {op:>10.0f} {np_:>10.0f} {tex[0]:>8} (old {tex[1]}), atlas {area(n[0])} texels (old {area(o[0])}, {area(n[0])/area(o[0]):.2f}x), covered lumels {n[0].get('covered_lumels')}, texels {n[0].get('covered_texels')}")
PY
  done
done
