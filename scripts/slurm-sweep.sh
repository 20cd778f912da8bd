#!/usr/bin/env bash
# A flexhil sweep as a Slurm array job: one task per point, every task on any node that sees
# the shared output folder; then one collect. Submit from the repository root:
#
#   n=$(target/release/flexhil sweep config/sweeps/learning_rate.toml --count | head -1 | cut -d' ' -f1)
#   jid=$(sbatch --parsable --array=0-$((n - 1)) scripts/slurm-sweep.sh config/sweeps/learning_rate.toml /shared/lr)
#   sbatch --dependency=afterok:$jid --wrap "target/release/flexhil collect --out /shared/lr"
#
#SBATCH --job-name=flexhil-sweep
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=flexhil-sweep-%A_%a.log
set -euo pipefail
spec=${1:?usage: slurm-sweep.sh SPEC OUT_DIR}
out=${2:?usage: slurm-sweep.sh SPEC OUT_DIR}
exec target/release/flexhil sweep "$spec" --index "${SLURM_ARRAY_TASK_ID:?not an array task}" --out "$out"
