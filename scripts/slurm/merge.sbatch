#!/usr/bin/env bash
# Merges the shards of an array job of mine.sbatch into OUT_PREFIX/merged (one index, one
# report). Submit it with --dependency=afterok:<array job id>. Set DEPTHMINE to the binary if it
# is not on PATH.
#SBATCH --job-name=depthmine-merge
#SBATCH --output=depthmine-merge-%j.log
set -euo pipefail
prefix="${1:?usage: merge.sbatch OUT_PREFIX}"
exec "${DEPTHMINE:-depthmine}" merge "$prefix"/shards/* --out "$prefix/merged"
