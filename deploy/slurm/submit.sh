#!/bin/bash
# bash deploy/slurm/submit.sh SCENE.ini N: N array tasks, then the dependent merge.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
export SCENE=$(realpath "$1") TILES=${2:-8}
export PARTS=${PARTS:-$PWD/parts} OUT=${OUT:-$PWD/lightmap.exr}
jid=$(sbatch --parsable --export=ALL --array=0-$((TILES - 1)) "$here/bake.sbatch")
sbatch --export=ALL --dependency=afterok:"$jid" "$here/merge.sbatch"
