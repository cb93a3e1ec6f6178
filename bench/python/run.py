#!/usr/bin/env python3
"""DataLoader throughput of the Python package: `depthmine.YouTube3D` through
`torch.utils.data.DataLoader(num_workers=2, batch_size=4)` against a plain-Python loader of the
same files (Pillow decodes the JPEG, `np.load` the annotation) under the same DataLoader, on
the mined demo dataset. Prints images/s (median of --reps epochs) and the ratio.

Runs in its own virtualenv (bench/python/.venv, Debian's python3 with its CPU python3-torch
through --system-site-packages; Pillow from PyPI), never a product dependency.

Usage: python3 bench/python/run.py [--dataset DIR] [--reps 5] [--workers 2]
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
VENV = HERE / ".venv"


def ensure_venv():
    py = VENV / "bin" / "python"
    if os.environ.get("DEPTHMINE_PY_BENCH") == "1":
        return
    if not py.exists():
        subprocess.check_call(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)])
    subprocess.check_call([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", str(ROOT / "python"), "pillow"])
    os.environ["DEPTHMINE_PY_BENCH"] = "1"
    os.execv(str(py), [str(py), *sys.argv])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", type=Path, help="a mined dataset (default: depthmine demo into a temp dir)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    ensure_venv()
    import numpy as np
    import torch
    from PIL import Image

    import depthmine

    dataset = args.dataset
    if dataset is None:
        target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        subprocess.check_call(["cargo", "build", "--release", "-q", "-p", "depthmine"], cwd=ROOT)
        dataset = Path(tempfile.mkdtemp()) / "demo"
        subprocess.check_call([str(target / "release" / "depthmine"), "demo", "--out", str(dataset)], stdout=subprocess.DEVNULL)

    class PlainLoader(torch.utils.data.Dataset):
        """What a user writes without the package: index.csv, Pillow, np.load."""

        def __init__(self, root):
            self.root = Path(root)
            self.rows = list(csv.reader(open(self.root / "index.csv")))

        def __len__(self):
            return len(self.rows)

        def __getitem__(self, i):
            image, annotation = self.rows[i]
            img = np.array(Image.open(self.root / image).convert("RGB"))  # writable, as torch wants
            return img, np.load(self.root / annotation)

    def epoch_rate(ds):
        loader = torch.utils.data.DataLoader(ds, batch_size=4, num_workers=args.workers, collate_fn=depthmine.collate_pairs)
        t = time.perf_counter()
        n = sum(len(images) for images, _ in loader)
        return n / (time.perf_counter() - t)

    def median(v):
        v = sorted(v)
        return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])

    ours, plain = depthmine.YouTube3D(dataset), PlainLoader(dataset)
    assert len(ours) == len(plain)
    a, b = [], []
    for _ in range(args.reps):  # interleaved, so machine noise hits both alike
        a.append(epoch_rate(ours))
        b.append(epoch_rate(plain))
    h, w = ours[0][0].shape[:2]
    print(f"dataset: {dataset} ({len(ours)} images, {w}×{h}), DataLoader batch 4, {args.workers} workers, {args.reps} epochs")
    print(f"depthmine.YouTube3D   {median(a):8.1f} images/s")
    print(f"Pillow + np.load      {median(b):8.1f} images/s")
    print(f"ratio                 {median(a) / median(b):8.2f}×")


if __name__ == "__main__":
    main()
