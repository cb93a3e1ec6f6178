#!/usr/bin/env bash
# The Python package's suite (python/tests) in a fresh virtualenv: `pip install ./python`
# (maturin builds the extension into the shared cargo target dir), then pytest against the
# release binary. PyTorch is Debian's CPU build (python3-torch, seen through
# --system-site-packages): PyPI's Linux torch wheels are the CUDA ones (3 GB with their
# nvidia-* dependencies) and the CPU wheel index is not a registry these machines reach.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
cargo build --release --workspace --features depthmine-features/kornia
venv="$(mktemp -d)/venv"
trap 'rm -rf "$(dirname "$venv")"' EXIT
/usr/bin/python3 -m venv --system-site-packages "$venv"
# numpy < 2 and pyarrow < 20: Debian's torch is built against NumPy 1.x, and newer pyarrow
# (for Hugging Face datasets) needs NumPy 2.
"$venv/bin/pip" install -q --disable-pip-version-check ./python pytest pycolmap webdataset datasets pillow "numpy<2" "pyarrow<20"
HF_DATASETS_OFFLINE=1 HF_HUB_OFFLINE=1 DEPTHMINE_BIN="$CARGO_TARGET_DIR/release/depthmine" "$venv/bin/python" -m pytest -q python/tests
