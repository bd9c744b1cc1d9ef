#!/bin/bash
# One shard of a cfp-mc study per array task. Submit with
#   sbatch --array=1-N specs/slurm/array.sbatch SPEC OUT_DIR
# then merge once every task has finished:
#   sbatch --dependency=afterok:<jobid> specs/slurm/summarize.sbatch OUT_DIR
# Shards write disjoint part files into one OUT_DIR on a shared file system.
# A task that was killed (preempted, out of time) is completed by resubmitting
# it: --resume keeps the parts it had written.
#SBATCH --job-name=cfp-mc
#SBATCH --output=logs/cfp-mc_%A_%a.out
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
set -euo pipefail
spec=${1:?usage: sbatch --array=1-N array.sbatch SPEC OUT_DIR}
out=${2:?usage: sbatch --array=1-N array.sbatch SPEC OUT_DIR}
cfp_mc=${CFP_MC:-cfp-mc}
shard="${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}"
echo "cfp-mc shard $shard of $spec -> $out on $(hostname) (job ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID})"
exec "$cfp_mc" run "$spec" --out "$out" --shard "$shard" --threads "${SLURM_CPUS_PER_TASK:-1}" --resume
