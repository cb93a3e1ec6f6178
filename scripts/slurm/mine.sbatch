#!/usr/bin/env bash
# One task of a Slurm array job: mines its share of the inputs into its own shard folder.
#
#   jobid=$(sbatch --parsable --array=0-99 scripts/slurm/mine.sbatch videos.txt /data/run1)
#   sbatch --dependency=afterok:$jobid scripts/slurm/merge.sbatch /data/run1
#
# Arguments: INPUT_LIST (one video per line; depthmine's @list syntax), OUT_PREFIX (shards go to
# OUT_PREFIX/shards/<task>), then any further `depthmine mine` options (the same for every task:
# merge refuses shards mined with different options). The task index comes from
# SLURM_ARRAY_TASK_ID, the shard count from SLURM_ARRAY_TASK_COUNT; a rerun of a task resumes
# its shard. Set DEPTHMINE to the binary if it is not on PATH.
#SBATCH --job-name=depthmine-mine
#SBATCH --cpus-per-task=2
#SBATCH --output=depthmine-mine-%A_%a.log
set -euo pipefail
list="${1:?usage: mine.sbatch INPUT_LIST OUT_PREFIX [mine options]}"
prefix="${2:?usage: mine.sbatch INPUT_LIST OUT_PREFIX [mine options]}"
shift 2
: "${SLURM_ARRAY_TASK_ID:?not inside a Slurm array job (sbatch --array=0-N)}"
count="${SLURM_ARRAY_TASK_COUNT:?not inside a Slurm array job}"
mkdir -p "$prefix/shards"
exec "${DEPTHMINE:-depthmine}" mine "@$list" --out "$prefix/shards/$SLURM_ARRAY_TASK_ID" \
  --shards "$count" --jobs "${SLURM_CPUS_PER_TASK:-1}" --no-progress "$@"
