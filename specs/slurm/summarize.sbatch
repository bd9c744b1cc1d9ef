#!/bin/bash
# Merge the shards of a study written by array.sbatch: rebuilds summary.json
# and manifest.json, and fails (exit 1) if any run is missing. Submit with
#   sbatch --dependency=afterok:<array jobid> specs/slurm/summarize.sbatch OUT_DIR
#SBATCH --job-name=cfp-mc-summarize
#SBATCH --output=logs/cfp-mc-summarize_%j.out
#SBATCH --ntasks=1
set -euo pipefail
out=${1:?usage: sbatch summarize.sbatch OUT_DIR}
exec "${CFP_MC:-cfp-mc}" summarize "$out"
