#!/usr/bin/env bash
# Checks that the workspace's crate graph has no edge against the data flow: every crate
# depends only on crates of lower layers (docs/architecture.md §2), and the depth network does
# not pull in OpenCV or FFmpeg. Exits 1 naming the offending edge.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo metadata --format-version 1 --no-deps | /usr/bin/env python3 -c '
import json, sys
layer = {
    "depthmine-dataset": 0,
    "depthmine-geometry": 1, "depthmine-features": 1, "depthmine-groundtruth": 1,
    "depthmine-video": 1, "depthmine-synth": 1, "depthmine-plot": 1,
    "depthmine-pipeline": 2, "depthmine-qanet": 2, "depthmine-depth": 2, "depthmine-export": 2,
    "depthmine-mine": 3,
    "depthmine": 4, "depthmine-bench": 4, "depthmine-python": 4,
}
bad = []
for p in json.load(sys.stdin)["packages"]:
    name = p["name"]
    if name not in layer:
        bad.append(f"{name}: not in the layer table of scripts/check-crate-graph.sh")
        continue
    for d in p["dependencies"]:
        dep = d["name"]
        if d["kind"] is None and dep in layer and layer[dep] >= layer[name]:
            bad.append(f"{name} (layer {layer[name]}) depends on {dep} (layer {layer[dep]})")
for b in bad:
    print("crate graph:", b, file=sys.stderr)
sys.exit(1 if bad else 0)
'
if cargo tree -p depthmine-depth --edges normal --prefix none | grep -qE '^(opencv|ffmpeg-next) '; then
  echo "crate graph: depthmine-depth depends on OpenCV or FFmpeg" >&2
  exit 1
fi
echo "crate graph: every edge points down the data flow"
