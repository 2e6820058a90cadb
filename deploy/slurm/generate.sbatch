#!/usr/bin/env bash
# One shard of a generation per array task:
#   sbatch --array=0-$((N-1)) deploy/slurm/generate.sbatch SCENARIO OUT
# OUT must be on a filesystem every node sees. --resume makes a resubmitted array skip
# the shards that finished and keep the finished parts of a killed one.
#SBATCH --job-name=feedlab-generate
#SBATCH --cpus-per-task=1
set -euo pipefail
scenario=${1:?usage: generate.sbatch SCENARIO OUT}
out=${2:?usage: generate.sbatch SCENARIO OUT}
: "${SLURM_ARRAY_TASK_ID:?submit as an array job (sbatch --array=0-N-1)}"
exec "${FEEDLAB:-feedlab}" generate --scenario "$scenario" --out "$out" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --resume --jobs "${SLURM_CPUS_PER_TASK:-1}"
