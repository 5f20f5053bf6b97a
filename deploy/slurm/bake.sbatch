#!/bin/bash
# One part a task: Slurm sets SLURM_ARRAY_TASK_ID, which `lumel bake --tiles N` reads
# when --tile-index is absent. Submit with submit.sh (it adds the merge job).
#SBATCH --job-name=lumel-bake
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=24:00:00
set -euo pipefail
SCENE=${SCENE:-$PWD/scene.ini}
PARTS=${PARTS:-$PWD/parts}
TILES=${TILES:-8}
mkdir -p "$PARTS"
lumel bake "$SCENE" --tiles "$TILES" -o "$PARTS/part-$SLURM_ARRAY_TASK_ID.exr" --quiet
