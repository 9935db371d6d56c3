#!/usr/bin/env bash
# A sweep as a Slurm job array: each array task runs one shard on the cores Slurm gives it, then a
# dependent job merges the shards into the outputs of the whole sweep.
#
#   sbatch --array=0-7 docs/cluster/slurm_sweep.sh sweeps/exp1_starts.toml out/sweep_exp1
#   sbatch --dependency=afterok:<JOBID> --wrap \
#     "dmp-ibvs sweep-merge out/sweep_exp1/shard* -o out/sweep_exp1/merged"
#
# Run k of the sweep lands in shard k mod N whatever the array size, and its scene depends only on
# the sweep file's seed and k, so the merged runs.csv equals the one of an unsharded sweep.
# DMP_IBVS names the binary (default: `dmp-ibvs` on the PATH); sbatch passes the submitting
# shell's environment on. tests/integration/slurm.rs submits this very script to a one-node Slurm
# (with --cpus-per-task=1 on its 2 cores) and checks the merged runs.csv against an unsharded sweep.
#SBATCH --job-name=dmp-ibvs-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%A_%a.log
set -euo pipefail
sweep=${1:?usage: sbatch --array=0-N slurm_sweep.sh SWEEP.toml OUT_DIR}
out=${2:?usage: sbatch --array=0-N slurm_sweep.sh SWEEP.toml OUT_DIR}
"${DMP_IBVS:-dmp-ibvs}" sweep "$sweep" \
  -o "$out/shard$SLURM_ARRAY_TASK_ID" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT"
