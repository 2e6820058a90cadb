#!/usr/bin/env bash
# One shard of a study's folds per array task, into the results folder's fold cache:
#   sbatch --array=0-$((N-1)) deploy/slurm/study.sbatch EXPERIMENT RESULTS
# The experiment's dataset must exist (generate and merge it first).
#SBATCH --job-name=feedlab-study
#SBATCH --cpus-per-task=1
set -euo pipefail
experiment=${1:?usage: study.sbatch EXPERIMENT RESULTS}
results=${2:?usage: study.sbatch EXPERIMENT RESULTS}
: "${SLURM_ARRAY_TASK_ID:?submit as an array job (sbatch --array=0-N-1)}"
exec "${FEEDLAB:-feedlab}" experiment "$experiment" --out "$results" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --jobs "${SLURM_CPUS_PER_TASK:-1}"
