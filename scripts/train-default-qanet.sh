#!/usr/bin/env bash
# Reproduces the shipped QANet model (models/qanet-default.json) and its test figures
# (models/qanet-default.eval.json): synthetic training sequences from seeds 1000–1119,
# a held-out test set from seeds 5000–5039 (other scenes), 8 epochs, seed 0.
set -euo pipefail
cd "$(dirname "$0")/.."
export DEPTHMINE=${DEPTHMINE:-target/release/depthmine}
data=${1:-target/qanet-data}
scripts/build-synthetic-set.sh "$data/train" 120 1000 30
scripts/build-synthetic-set.sh "$data/test" 40 5000 30
"$DEPTHMINE" qanet train --train "$data/train/set.jsonl" --out models/qanet-default.json --epochs 8 --seed 0 --no-progress
"$DEPTHMINE" qanet eval --model models/qanet-default.json --data "$data/test/set.jsonl" --json > models/qanet-default.eval.json
cat models/qanet-default.eval.json
