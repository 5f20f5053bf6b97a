#!/usr/bin/env bash
# Writes the stored cpu bakes tests/quality.rs compares against (it checks on 8 rows of
# each that they are what today's code bakes, and names this script when they are not):
# every shipped scene's `reference` and `high` at 256² and the pairs (reference, doubled) of the
# convergence test; and the 64² bounce references of tests/bounces.rs and its gather pair
# (LUMEL_BOUNCE_REFERENCES=0 skips them). About 50 minutes on a 2-core machine.
#   bash tests/references/make.sh                 every reference
#   LUMEL_REFERENCES=hills,forest bash tests/references/make.sh     those scenes only
#   LUMEL_QUALITIES=high LUMEL_BOUNCE_REFERENCES=0 bash tests/references/make.sh   the `high` bakes only
#   LUMEL_REFERENCES=none LUMEL_PAIRS=jacksboro-svf bash tests/references/make.sh   a pair only
set -euo pipefail
cd "$(dirname "$0")/../.."
LUMEL_WRITE_REFERENCES=1 cargo test --release --test suite -- --ignored --exact quality::write_references --nocapture
# The bounce references tests/bounces.rs holds both bakers to (64², a few minutes).
if [ "${LUMEL_BOUNCE_REFERENCES:-1}" = 1 ]; then
  # The gather pair of its convergence test (hills, 64²: about 5 minutes).
  LUMEL_WRITE_REFERENCES=1 cargo test --release --test suite -- --ignored --exact bounces::write_gather_pair --nocapture
  cargo build --release
  for sb in "hills 1" "canyon 2" "canyon-dusk 2" "village-summer 2"; do
    set -- $sb
    ./target/release/lumel bake "scenes/$1.ini" --backend cpu --quality reference --bounces "$2" \
      --size 64 -o "tests/references/$1-64-bounces$2.exr" --quiet
  done
fi
