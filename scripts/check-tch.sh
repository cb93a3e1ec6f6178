#!/usr/bin/env bash
# Builds depthmine with burn's libtorch backend (cargo feature `tch`) against PyTorch 2.9.0 from
# PyPI (a virtualenv under target/, ~7 GB with its CUDA libraries; never a product dependency),
# then trains the same small hourglass one epoch on `cpu` (flex) and on libtorch, and evaluates
# each model on both backends: a model file must give the same WHDR wherever it is evaluated.
# On a machine with an NVIDIA GPU and driver, DEVICE=tch-cuda trains on the GPU instead.
set -euo pipefail
cd "$(dirname "$0")/.."
work=target/tch-check
venv=target/torch-venv
device=${DEVICE:-tch}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -c 'import torch; assert torch.__version__.startswith("2.9.0")' 2>/dev/null ||
    "$venv/bin/pip" install -q "torch==2.9.0"
export CARGO_TARGET_DIR=${TCH_TARGET_DIR:-target/tch-build}
VIRTUAL_ENV="$PWD/$venv" PATH="$PWD/$venv/bin:$PATH" LIBTORCH_USE_PYTORCH=1 \
    cargo build --release -q -p depthmine --features tch
bin="$CARGO_TARGET_DIR/release/depthmine"
export LD_LIBRARY_PATH="$("$venv/bin/python" -c 'import os, torch; print(os.path.join(os.path.dirname(torch.__file__), "lib"))')"
mkdir -p "$work"
[ -f "$work/demo/index.csv" ] || "$bin" demo --out "$work/demo" --no-progress > /dev/null
for d in cpu "$device"; do
    /usr/bin/time -f "$d: %e s wall" "$bin" depth train --train "$work/demo/index.csv" --out "$work/model_$d.dmd" \
        --epochs 1 --seed 0 --device "$d" --no-progress
    for e in cpu "$device"; do
        printf '%s-trained model evaluated on %s: ' "$d" "$e"
        "$bin" depth eval --model "$work/model_$d.dmd" --test "$work/demo/index.csv" --device "$e" --json
    done
done
