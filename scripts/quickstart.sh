#!/usr/bin/env bash
# Quick start, step 1: set up a fresh machine (as root), build, and run depthmine's main job
# on its embedded default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cargo build --release --workspace --features depthmine-features/kornia
target=${CARGO_TARGET_DIR:-target}
"$target/release/depthmine" demo
