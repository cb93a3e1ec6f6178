#!/usr/bin/env bash
# Installs the Debian packages depthmine builds and tests against (docs/architecture.md §10).
# Idempotent: does nothing when every package is already installed. Needs root.
set -euo pipefail
PACKAGES=(
  clang libclang-dev pkg-config                      # bindgen (ffmpeg-next, opencv)
  libopencv-dev                                      # SIFT and matching (features crate)
  libturbojpeg0-dev                                  # JPEG writing (mine crate)
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev libavfilter-dev libavdevice-dev
  ffmpeg                                             # the CLI encodes test videos
  libfontconfig1-dev fonts-dejavu-core               # plots
  python3 python3-venv python3-numpy                 # format checks with numpy, benchmark anchors
  python3-pip python3-torch                          # the Python package's suite (CPU PyTorch)
  slurm-wlm munge                                    # the Slurm array-job test (scripts/slurm/test.sh)
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
command -v cargo >/dev/null || { echo "error: cargo (Rust toolchain) not found on PATH" >&2; exit 1; }
