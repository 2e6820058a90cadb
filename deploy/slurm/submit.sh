#!/usr/bin/env bash
# Submits a sharded generation or study with its closing step chained after it, and
# prints the closing step's job id (wait for it, or chain more after it).
#
#   deploy/slurm/submit.sh generate SCENARIO N OUT [AFTER_JOB]
#   deploy/slurm/submit.sh study EXPERIMENT N RESULTS [AFTER_JOB]
#
# Logs go to OUT.logs/ (beside the output, not in it). FEEDLAB names the binary
# (default: feedlab on PATH); extra sbatch options can come in SBATCH_OPTIONS.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
usage="usage: submit.sh generate|study FILE N OUT [AFTER_JOB]"
kind=${1:?$usage}; file=${2:?$usage}; n=${3:?$usage}; out=${4:?$usage}; after=${5:-}
[[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: N must be a whole number from 1, got '$n'" >&2; exit 2; }
case "$kind" in
    generate) array=generate.sbatch; closing=merge.sbatch; closing_args=("$out") ;;
    study) array=study.sbatch; closing=report.sbatch; closing_args=("$file" "$out") ;;
    *) echo "submit.sh: the first argument is generate or study, got '$kind'" >&2; exit 2 ;;
esac
logs="$out.logs"
mkdir -p "$logs"
common=(--parsable --kill-on-invalid-dep=yes --output="$logs/%x-%A_%a.out" ${SBATCH_OPTIONS:-})
dependency=()
[[ -n "$after" ]] && dependency=(--dependency="afterok:$after")
array_job=$(sbatch "${common[@]}" "${dependency[@]}" --array="0-$((n - 1))" "$here/$array" "$file" "$out")
array_job=${array_job%%;*}
closing_job=$(sbatch "${common[@]}" --dependency="afterok:$array_job" "$here/$closing" "${closing_args[@]}")
echo "${closing_job%%;*}"
