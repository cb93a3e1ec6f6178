#!/usr/bin/env bash
# Builds a synthetic QANet training set: N sequences from `depthmine synth` (seeds FIRST..FIRST+N-1,
# scenarios drawn from the seed, textures from shared/data/textures when present), then
# `depthmine qanet build-set` on all of them.
# Usage: scripts/build-synthetic-set.sh OUT_DIR N [FIRST_SEED] [PAIRS_PER_SEQUENCE]
# $BUILD_SET_FLAGS: more flags for build-set (e.g. --pose-refinement); $SYNTH_FLAGS: more flags
# for synth (e.g. --tilt 10). Sequences already in OUT_DIR are kept as they are, so a change of
# $SYNTH_FLAGS needs a fresh OUT_DIR.
set -euo pipefail
out=${1:?OUT_DIR}; n=${2:?N}; first=${3:-1000}; pairs=${4:-30}
bin=${DEPTHMINE:-target/release/depthmine}
textures=()
[ -d ../shared/data/textures ] && textures=(--textures ../shared/data/textures)
mkdir -p "$out/sequences"
start=$(date +%s)
seq "$first" $((first + n - 1)) | xargs -P "$(nproc)" -I{} sh -c \
  "[ -d '$out/sequences/seq{}' ] || '$bin' -q synth --out '$out/sequences/seq{}' --seed {} --frames 40 ${textures[*]:-} ${SYNTH_FLAGS:-} > /dev/null"
echo "generated $n sequences in $(( $(date +%s) - start )) s" >&2
"$bin" qanet build-set --rgbd "$out"/sequences/seq* --pairs-per-sequence "$pairs" --gap 1:20 --seed "$first" \
  ${BUILD_SET_FLAGS:-} --out "$out/set.jsonl"
echo "total $(( $(date +%s) - start )) s" >&2
