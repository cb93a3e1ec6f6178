#!/usr/bin/env bash
# Copies synthetic TUM-layout sequences cropped off-centre, so their principal point is not the
# image centre (as on real cameras: NYU's Kinect sits 6 px right and 14 px below the centre of
# 640×480), while SfM still assumes a centred one. Each sequence loses DX columns and DY rows;
# how many of them come off the left and top (0..DX, 0..DY) follows from its name's checksum,
# so every run crops alike. RGB and depth frames are cropped alike (losslessly) and
# intrinsics.txt gets the shifted principal point; poses and timestamps are unchanged.
# Sequences already copied are kept.
# Usage: scripts/offcentre-sequences.sh SRC_DIR DST_DIR [DX=16] [DY=16]
set -euo pipefail
src=${1:?SRC_DIR (holding seq*/)}; dst=${2:?DST_DIR}; dx=${3:-16}; dy=${4:-16}
mkdir -p "$dst"
for seq in "$src"/seq*; do
  name=$(basename "$seq")
  [ -f "$dst/$name/rgb.txt" ] && continue
  sum=$(printf '%s' "$name" | cksum | cut -d' ' -f1)
  x0=$((sum % (dx + 1))); y0=$((sum / (dx + 1) % (dy + 1)))
  read -r w h < <(ffprobe -v error -select_streams v -show_entries stream=width,height -of csv=p=0:s=x "$seq/rgb/0000.png" | tr x ' ')
  tmp="$dst/$name.partial"
  rm -rf "$tmp"
  mkdir -p "$tmp/rgb" "$tmp/depth"
  for f in "$seq"/*; do
    case "$(basename "$f")" in rgb|depth|intrinsics.txt) ;; *) cp -r "$f" "$tmp/" ;; esac
  done
  for d in rgb depth; do
    ffmpeg -v error -y -i "$seq/$d/%04d.png" -vf "crop=$((w - dx)):$((h - dy)):$x0:$y0" -start_number 0 "$tmp/$d/%04d.png"
    if [ "$(ls "$seq/$d" | wc -l)" != "$(ls "$tmp/$d" | wc -l)" ]; then
      echo "$seq: frame count of $d changed by cropping" >&2; exit 1
    fi
  done
  # fx fy cx cy [metres per unit]: the principal point moves with the crop's origin.
  awk -v x0="$x0" -v y0="$y0" '{ $3 = $3 - x0; $4 = $4 - y0; print }' "$seq/intrinsics.txt" > "$tmp/intrinsics.txt"
  mv "$tmp" "$dst/$name"
done
