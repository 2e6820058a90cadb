#!/usr/bin/env bash
# Writes a study's report from the folds study.sbatch cached (chain it with
# --dependency=afterok on the array): every fold is found, none is rerun.
#SBATCH --job-name=feedlab-report
#SBATCH --cpus-per-task=1
set -euo pipefail
exec "${FEEDLAB:-feedlab}" experiment "${1:?usage: report.sbatch EXPERIMENT RESULTS}" --out "${2:?usage: report.sbatch EXPERIMENT RESULTS}" --jobs 1
