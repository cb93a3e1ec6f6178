#!/usr/bin/env bash
# Prints one SHA-256 per mined file of a dataset folder (index.csv, records.jsonl without its
# timing fields, every .npy and .jpg), then one digest of them all: two runs that write the same
# data print the same last line. Used to check that a refactor leaves the output byte-identical.
set -euo pipefail
dir="${1:?usage: output-digest.sh DATASET_DIR}"
cd "$dir"
{
  sha256sum index.csv
  # Timings differ between runs; everything else in a record must not.
  /usr/bin/python3 - <<'PY'
import hashlib, json
with open("records.jsonl") as f:
    rows = [json.loads(line) for line in f if line.strip()]
for r in rows:
    r.pop("timings_ms", None)
blob = "\n".join(json.dumps(r, sort_keys=True) for r in rows).encode()
print(hashlib.sha256(blob).hexdigest(), " records.jsonl(minus timings_ms)")
PY
  find annotations images -type f \( -name '*.npy' -o -name '*.jpg' \) | LC_ALL=C sort | xargs -r sha256sum
} > .digest.txt
cat .digest.txt | wc -l | sed 's/^/files: /'
sha256sum < .digest.txt | cut -d' ' -f1 | sed 's/^/digest: /'
rm -f .digest.txt
