#!/usr/bin/env bash
# The cost of an image sky (docs/skies.md, issue 46): hills at SIZE² (default 256) under
# `lumel sky --turbidity 3 --pitch 30 --yaw 45` against hills under a uniform sky of the
# same E on open flat ground (the map's cosine-weighted mean per channel), both with the
# hills' sun, cpu and Vulkan at QUALITY (default normal), RUNS (default 3) runs each,
# interleaved, medians side by side. With REF=1 also each bake's error against the cpu
# `reference` of its own sky (mean and p99 of |Δ|/E per channel, over all channels).
#   bash benches/image-sky.sh            # SIZE=256 QUALITY=normal RUNS=3 REF=0
set -euo pipefail
cd "$(dirname "$0")/.."
SIZE=${SIZE:-256}
QUALITY=${QUALITY:-normal}
RUNS=${RUNS:-3}
REF=${REF:-0}
cargo build --release -q
L=$PWD/target/release/lumel
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cp scenes/hills.png "$W/"
"$L" sky -o "$W/sky.exr" --turbidity 3 --pitch 30 --yaw 45 --size 512 >/dev/null
# E of open flat ground under the map, per channel, as 0–255 colour values.
read -r R G B < <(python3 - "$W/sky.exr" <<'PY'
import sys, OpenEXR, Imath, numpy as np
f = OpenEXR.InputFile(sys.argv[1]); dw = f.header()['dataWindow']
W, H = dw.max.x + 1, dw.max.y + 1
lat = (0.5 - (np.arange(H) + 0.5) / H) * np.pi
w = np.where(lat > 0, np.cos(lat) * np.sin(lat), 0) * (2 * np.pi / W) * (np.pi / H) / np.pi
e = [float((np.frombuffer(f.channel(c, Imath.PixelType(Imath.PixelType.FLOAT)), np.float32).reshape(H, W) * w[:, None]).sum()) for c in 'RGB']
print(*[f'{255 * v:.4f}' for v in e])
PY
)
head="[terrain]\nsize = 256\nheight = 48\nheightmap = hills.png\nlightmapsize = $SIZE\n"
sun="[light]\ntype = 2\npitch = 30\nyaw = 45\nred = 255\ngreen = 240\nblue = 215\n"
printf "$head\n[light]\ntype = 5\nfile = sky.exr\n\n$sun" > "$W/image.ini"
printf "$head\n[light]\ntype = 1\nred = $R\ngreen = $G\nblue = $B\n\n$sun" > "$W/uniform.ini"
echo "uniform sky colour (E of the map on flat ground): $R $G $B"
declare -A T
for run in $(seq "$RUNS"); do
  for b in cpu vulkan; do
    for s in uniform image; do
      t0=$(date +%s.%N)
      "$L" bake "$W/$s.ini" --backend "$b" --quality "$QUALITY" -o "$W/$s-$b.exr" -q
      t=$(echo "$(date +%s.%N) - $t0" | bc)
      T[$s-$b]="${T[$s-$b]:-} $t"
    done
  done
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
echo "| baker | uniform sky (s) | image sky (s) | image / uniform |"
echo "|---|---|---|---|"
for b in cpu vulkan; do
  u=$(echo "${T[uniform-$b]}" | median); i=$(echo "${T[image-$b]}" | median)
  printf "| %s | %.2f | %.2f | %.2f |\n" "$b" "$u" "$i" "$(echo "$i / $u" | bc -l)"
done
if [ "$REF" = 1 ]; then
  for s in uniform image; do
    "$L" bake "$W/$s.ini" --backend cpu --quality reference -o "$W/$s-ref.exr" -q
    for b in cpu vulkan; do
      python3 - "$W/$s-ref.exr" "$W/$s-$b.exr" "$R" "$G" "$B" "$s $b $QUALITY" <<'PY'
import sys, OpenEXR, Imath, numpy as np
def rd(p):
    f = OpenEXR.InputFile(p); dw = f.header()['dataWindow']; W, H = dw.max.x + 1, dw.max.y + 1
    return np.stack([np.frombuffer(f.channel(c, Imath.PixelType(Imath.PixelType.FLOAT)), np.float32).reshape(H, W) for c in 'RGB'], -1).astype(np.float64)
e = np.array([float(v) / 255 for v in sys.argv[3:6]])
d = np.abs(rd(sys.argv[2]) - rd(sys.argv[1])) / e
print(f"{sys.argv[6]}: mean |Δ|/E {d.mean():.5f}, p99 {np.percentile(d, 99):.4f}")
PY
    done
  done
fi
