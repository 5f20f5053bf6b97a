#!/bin/bash
# Runs after every task of the bake array succeeded (submit.sh: --dependency=afterok).
#SBATCH --job-name=lumel-merge
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
set -euo pipefail
PARTS=${PARTS:-$PWD/parts}
OUT=${OUT:-$PWD/lightmap.exr}
lumel merge "$PARTS"/part-*.exr -o "$OUT"
