#!/usr/bin/env bash
# After deploy/slurm-demo.sh's array has succeeded (submit with --dependency=afterok:JOBID):
# checks that the folder holds every frame of the demo (`game gif --demo` refuses a gap,
# naming the first missing frame) and writes light_kinds.gif from them.
#SBATCH --job-name=demo-light-kinds-gif
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:30:00
#SBATCH --output=demo-light-kinds-gif-%j.log
set -euo pipefail

FRAMES="${FRAMES:-$HOME/scene-engine/frames}"
IMAGE="${IMAGE:-$HOME/scene-engine/scene-engine.sif}"

apptainer exec --bind "$FRAMES:/frames" "$IMAGE" \
    game gif /frames --demo /app/assets/demos/light_kinds.ron --out /frames/light_kinds.gif
