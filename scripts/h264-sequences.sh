#!/usr/bin/env bash
# Copies synthetic TUM-layout sequences with their frames passed through H.264 (libx264 at CRF,
# 4:2:0, one thread, bit-exact colour conversion: the same bytes on every machine) and decoded
# back, so SfM sees a real codec's artefacts; depth, poses and intrinsics are unchanged.
# Sequences already copied are kept. FILTER, when given, is an ffmpeg -vf chain applied before
# encoding (e.g. sensor noise: "noise=alls=6:allf=t").
# Usage: scripts/h264-sequences.sh SRC_DIR DST_DIR [CRF=28] [FILTER]
set -euo pipefail
src=${1:?SRC_DIR (holding seq*/)}; dst=${2:?DST_DIR}; crf=${3:-28}; filter=${4:-}
vf=(); [ -n "$filter" ] && vf=(-vf "$filter")
exact=(-threads 1 -sws_flags bitexact+accurate_rnd+full_chroma_int)
mkdir -p "$dst"
for seq in "$src"/seq*; do
  name=$(basename "$seq")
  [ -f "$dst/$name/rgb.txt" ] && continue
  tmp="$dst/$name.partial"
  rm -rf "$tmp"
  mkdir -p "$tmp/rgb"
  for f in "$seq"/*; do [ "$(basename "$f")" = rgb ] || cp -r "$f" "$tmp/"; done
  ffmpeg -v error -y -framerate 30 -i "$seq/rgb/%04d.png" ${vf[@]+"${vf[@]}"} -c:v libx264 -crf "$crf" -pix_fmt yuv420p \
    "${exact[@]}" "$tmp/clip.mp4"
  ffmpeg -v error -y -i "$tmp/clip.mp4" "${exact[@]}" -start_number 0 "$tmp/rgb/%04d.png"
  if [ "$(ls "$seq/rgb" | wc -l)" != "$(ls "$tmp/rgb" | wc -l)" ]; then
    echo "$seq: frame count changed through H.264" >&2; exit 1
  fi
  rm "$tmp/clip.mp4"
  mv "$tmp" "$dst/$name"
done
