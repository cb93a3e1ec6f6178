#!/usr/bin/env bash
# Fuzzes every reader of untrusted bytes (fuzz/fuzz_targets) with cargo-fuzz on nightly Rust:
# RUNS executions per target (default 1 000 000), from the seed corpus in fuzz/corpus (copied
# to a scratch folder, so the repository's corpus stays as committed). Prints one line per
# target: executions, seconds, and whether it crashed (the crashing input is kept in
# fuzz/artifacts/TARGET/). Exit 1 if any target crashed.
# Usage: scripts/fuzz.sh [RUNS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
shift || true
targets=("$@")
if ((${#targets[@]} == 0)); then
  targets=(npy pfm matches_json records_jsonl manifest diw_csv pose_lists depth_model qanet_model)
fi
command -v rustup >/dev/null && rustup toolchain list | grep -q nightly || {
  echo "error: nightly Rust is needed for cargo fuzz (rustup toolchain install nightly)" >&2
  exit 1
}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked --version 0.13.2
# The product's build never shares artifacts with the instrumented one.
export CARGO_TARGET_DIR=${FUZZ_TARGET_DIR:-${CARGO_TARGET_DIR:-target}-fuzz}
cargo +nightly fuzz build -s none --fuzz-dir fuzz
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
failed=0
for t in "${targets[@]}"; do
  mkdir -p "$scratch/$t"
  cp fuzz/corpus/"$t"/* "$scratch/$t/"
  start=$(date +%s%N)
  log="$scratch/$t.log"
  if cargo +nightly fuzz run -s none --fuzz-dir fuzz "$t" "$scratch/$t" -- \
      -runs="$runs" -seed=1 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 > "$log" 2>&1; then
    status=ok
  else
    status=CRASH
    failed=1
    tail -n 40 "$log" >&2
  fi
  ms=$((($(date +%s%N) - start) / 1000000))
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | awk '{print $2}' || true)
  printf '%-14s executions %10s  seconds %4d.%01d  %s\n' "$t" "${execs:-?}" $((ms / 1000)) $((ms % 1000 / 100)) "$status"
done
exit $failed
