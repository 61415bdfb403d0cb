#!/usr/bin/env bash
# A demo rendered by a Slurm job array: 8 tasks, each `game demo --shard auto/8`, which reads
# its index from SLURM_ARRAY_TASK_ID and writes its frames, named by their number in the whole
# demo, into one folder on the cluster's shared file system. docs/BATCH.md has the steps.
#
#     jobid=$(sbatch --parsable deploy/slurm-demo.sh)
#     sbatch --dependency=afterok:$jobid deploy/slurm-demo-gif.sh
#
# The array must run 0 to N-1: the task id is taken as the 0-based shard index, and a Slurm
# array may start anywhere (--array=1-8 would leave shard 0 unrendered and make task 8 fail).
# N, the array's size, and the N of --shard auto/N must be the same number (tests/batch.rs
# holds them equal).
#SBATCH --job-name=demo-light-kinds
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=demo-light-kinds-%A_%a.log
set -euo pipefail

# The shared folder the frames go to, and the image (`apptainer build scene-engine.sif
# docker-daemon://scene-engine:latest`, or from a registry).
FRAMES="${FRAMES:-$HOME/scene-engine/frames}"
IMAGE="${IMAGE:-$HOME/scene-engine/scene-engine.sif}"
mkdir -p "$FRAMES"

apptainer exec --bind "$FRAMES:/frames" "$IMAGE" \
    game demo /app/assets/demos/light_kinds.ron --headless --shard auto/8 --out /frames --size 1280x720
