#!/usr/bin/env bash
# Reproduces the shipped QANet model (models/qanet-default.json) and its test figures
# (models/qanet-default.eval.json): synthetic training sequences from seeds 1000–1119 passed
# through H.264 at CRF 28 (scripts/h264-sequences.sh: real footage is always compressed, and
# trained on compressed renders QANet ranks the real RGB-D sets better, docs/benchmarks.md), a
# held-out clean test set from seeds 5000–5039 (other scenes), 8 epochs, seed 0; then the
# default τ on validation sequences (seeds 3000–3029, through the same codec).
# Usage: scripts/train-default-qanet.sh [DATA_DIR]; $MODEL_OUT (default models/qanet-default.json)
# writes the model elsewhere, $BUILD_SET_FLAGS adds build-set flags (e.g. --pose-refinement),
# $SYNTH_FLAGS synth flags for the training and validation renders (the test set stays the
# shipped one's: e.g. --tilt 10; needs a fresh DATA_DIR), $TRAIN_FLAGS qanet train flags (e.g.
# --depth-cue).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEPTHMINE=${DEPTHMINE:-target/release/depthmine}
data=${1:-target/qanet-data}
model=${MODEL_OUT:-models/qanet-default.json}
scripts/build-synthetic-set.sh "$data/train" 120 1000 30
SYNTH_FLAGS= scripts/build-synthetic-set.sh "$data/test" 40 5000 30
scripts/build-synthetic-set.sh "$data/val" 30 3000 30
for part in train:1000 val:3000; do
  name=${part%%:*}; seed=${part##*:}; coded="$data/$name-h264-crf28"
  scripts/h264-sequences.sh "$data/$name/sequences" "$coded/sequences" 28
  "$DEPTHMINE" qanet build-set --rgbd "$coded"/sequences/seq* --pairs-per-sequence 30 --gap 1:20 --seed "$seed" \
    ${BUILD_SET_FLAGS:-} --out "$coded/set.jsonl" --no-progress
done
"$DEPTHMINE" qanet train --train "$data/train-h264-crf28/set.jsonl" --out "$model" --epochs 8 --seed 0 ${TRAIN_FLAGS:-} --no-progress
"$DEPTHMINE" qanet eval --model "$model" --data "$data/test/set.jsonl" --json > "${model%.json}.eval.json"
cat "${model%.json}.eval.json"
"$DEPTHMINE" qanet threshold --model "$model" --data "$data/val-h264-crf28/set.jsonl" --min-mean-quality 0.9
