#!/usr/bin/env bash
# Regenerates docs/objects/barn-before.png and barn-after.png: the village's barn as an
# engine shows `lumel export` (left) beside Cycles' path-traced truth (right), baked
# before issue 43 (charts across creases, covered points counted: `crease = 180` and
# LUMEL_PATCH_MEAN=1) and now, and prints each render's regions
# (tests/tools/engine-view.py: all, crease, interior, rim, foot). The village without
# its terrain material (albedo 0.3 everywhere on the ground, 0.5 on the houses), so
# the truth's diffuse surfaces have the export's albedos. Needs blender and
# python3-pil; about 2 minutes. LUMEL=path uses that binary instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${LUMEL:-}" ]; then
  cargo build --release -q
  LUMEL=target/release/lumel
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp scenes/village.png scenes/house.obj "$tmp/"
grep -v '^material' scenes/village.ini > "$tmp/after.ini"
sed 's/^objects = yes/objects = yes\ncrease = 180/' "$tmp/after.ini" > "$tmp/before.ini"
# The sun and sky of scenes/village.ini, the camera north-west of the barn, facing its gable.
view="400 300 128 35 120 255 245 225 75 85 105 0.3 0.5 14 20 70 34 5 96"
for tag in before after; do
  env=()
  [ "$tag" = before ] && env=(LUMEL_PATCH_MEAN=1)
  env "${env[@]}" "$LUMEL" bake "$tmp/$tag.ini" -o "$tmp/$tag.exr" --backend cpu --quiet > /dev/null
  "$LUMEL" export "$tmp/$tag.ini" --lightmap "$tmp/$tag.exr" -o "$tmp/$tag.glb" --quiet
  blender -b --python tests/tools/engine-view.py -- "$tmp/$tag.glb" "$tmp/$tag" $view 2>/dev/null \
    | grep '^LUMEL' | sed "s/^LUMEL/$tag:/"
done
python3 - "$tmp" <<'PY'
import sys
import numpy as np
from PIL import Image
tmp = sys.argv[1]
w, h = 400, 300
def srgb(x):
    x = np.clip(x, 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
for tag in ("before", "after"):
    e, t = (np.fromfile(f"{tmp}/{tag}-{k}.f32", "<f4").reshape(h, w, 3) for k in ("engine", "truth"))
    img = np.concatenate([srgb(e), np.ones((h, 4, 3)), srgb(t)], 1)
    Image.fromarray((img * 255).round().astype(np.uint8)).save(f"docs/objects/barn-{tag}.png")
PY
