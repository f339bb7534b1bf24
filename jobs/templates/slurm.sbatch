#!/bin/sh
# Bakes a Prosody job as a Slurm array: one array task per line, in `prosody plan` order.
#   N=$(prosody plan job.json | wc -l)
#   sbatch --array=0-$((N - 1)) jobs/templates/slurm.sbatch job.json
# Every task runs the same CLI; prosody reads SLURM_ARRAY_TASK_ID. Re-submitting the array renders
# only what is missing or changed (manifests). Exit 75 means retry; 65/66 mean the line's input is bad.
#SBATCH --job-name=prosody
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=prosody-%A_%a.log
set -eu
exec prosody bake "$1" --machine-readable
