#!/usr/bin/env python3
"""The paper's Table 1 in miniature: does QANet filtering train a better depth network?

1. Renders training clips with `depthmine synth` (seeds 7000…, every scenario) and mines them
   twice: YT (QANet-filtered, the default) and YT_UF (`--no-filter`). YT_UF-random is a seeded
   random subset of YT_UF with YT's image count.
2. Held-out test data with GT pairs: other synthetic clips (seeds 9000…) and the real RGB-D
   frames in ../shared/data/rgbd, 300 pairs per frame sampled from GT depth (ratio ≥ 1.02),
   written in the YouTube3D layout.
3. Trains the same small hourglass on each training set for the same time budget, and prints
   WHDR on each test set in the paper's layout. Results go to bench/out/table1.{md,json}.

YT_Col (the same frame pairs through off-the-shelf COLMAP via pycolmap with bundle adjustment)
is not built yet: its row is reported as missing.

Usage: python3 bench/table1/run.py [--clips 24] [--test-clips 6] [--minutes 8] [--frames 60]
"""
import argparse
import csv
import json
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import OUT, ROOT, build, ensure_venv  # noqa: E402

SCENARIOS = ["general", "forward", "sideways", "pure_rotation", "tiny_baseline", "moving_objects",
             "large_moving_object", "low_texture", "repetitive_texture", "photometric"]


def synth(binary, out, seed, scenario, frames):
    if (out / "rgb").is_dir():
        return
    shutil.rmtree(out, ignore_errors=True)
    subprocess.check_call([str(binary), "-q", "synth", "--out", str(out), "--seed", str(seed), "--frames", str(frames),
                           "--scenario", scenario], stdout=subprocess.DEVNULL)


def write_npy(path, rows):
    import numpy as np

    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, np.ascontiguousarray(rows, dtype=np.float32))


def gt_pairs(depth, rng, n=300, margin=1.02):
    """Pairs of valid pixels whose GT depths differ by ≥ margin: (y_A, x_A, y_B, x_B, r) in [0, 1]."""
    import numpy as np

    h, w = depth.shape
    ys, xs = np.nonzero(depth > 0)
    out = []
    for _ in range(20 * n):
        if len(out) >= n or len(ys) < 2:
            break
        i, j = rng.randrange(len(ys)), rng.randrange(len(ys))
        za, zb = depth[ys[i], xs[i]], depth[ys[j], xs[j]]
        if max(za, zb) / max(min(za, zb), 1e-9) < margin:
            continue
        out.append([(ys[i] + 0.5) / h, (xs[i] + 0.5) / w, (ys[j] + 0.5) / h, (xs[j] + 0.5) / w, 1.0 if za > zb else -1.0])
    return np.asarray(out, dtype=np.float32).T if out else None


def make_test_set(name, frames, out, seed):
    """frames: (rgb path, depth array in any unit) → a YouTube3D-layout test set."""
    import cv2

    rng = random.Random(seed)
    lines = []
    for k, (rgb, depth) in enumerate(frames):
        a = gt_pairs(depth, rng)
        if a is None:
            continue
        img = out / "images" / f"{k:05d}.png"
        img.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(img), cv2.imread(str(rgb)))
        write_npy(out / "annotations" / f"{k:05d}.npy", a)
        lines.append(f"images/{k:05d}.png,annotations/{k:05d}.npy")
    (out / "index.csv").write_text("\n".join(lines) + "\n")
    return out / "index.csv", len(lines)


def synthetic_test_frames(seqs, every=6):
    import cv2

    frames = []
    for seq in seqs:
        for rgb in sorted((seq / "rgb").glob("*.png"))[::every]:
            d = cv2.imread(str(seq / "depth" / rgb.name), cv2.IMREAD_UNCHANGED).astype("float64")
            # Moving objects are scene geometry too: the GT depth holds there as well.
            frames.append((rgb, d))
    return frames


def real_test_frames(data):
    import cv2

    frames = []
    for name in ["nyu_kinect_5", "icl_nuim_5"]:
        seq = data / "rgbd" / name
        for rgb in sorted((seq / "color").glob("*.png")):
            depth_file = next(iter(sorted((seq / "depth").glob(rgb.stem + ".*"))), None)
            d = cv2.imread(str(depth_file), cv2.IMREAD_UNCHANGED) if depth_file else None
            if d is not None:
                frames.append((rgb, d.astype("float64")))
    tum = data / "rgbd" / "tum_fr2_pair"
    for k in (1, 2):
        d = cv2.imread(str(tum / f"depth_{k}.png"), cv2.IMREAD_UNCHANGED)
        if d is not None:
            frames.append((tum / f"rgb_{k}.png", d.astype("float64")))
    return frames


def random_subset(uf_dir, count, seed, out_name="index_random.csv"):
    rows = [l for l in (uf_dir / "index.csv").read_text().splitlines() if l.strip()]
    rng = random.Random(seed)
    pick = sorted(rng.sample(rows, min(count, len(rows))))
    path = uf_dir / out_name
    path.write_text("\n".join(pick) + "\n")
    return path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", type=int, default=24)
    ap.add_argument("--test-clips", type=int, default=6)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--minutes", type=float, default=8.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    ensure_venv()
    binary = build("-p", "depthmine") / "depthmine"
    work = OUT / "table1"
    work.mkdir(parents=True, exist_ok=True)
    data = Path(os.environ.get("DEPTHMINE_SHARED_DATA", ROOT.parent / "shared" / "data"))
    t0 = time.time()
    train_seqs = [work / "clips" / f"train{7000 + i}" for i in range(args.clips)]
    test_seqs = [work / "clips" / f"test{9000 + i}" for i in range(args.test_clips)]
    for i, seq in enumerate(train_seqs):
        synth(binary, seq, 7000 + i, SCENARIOS[i % len(SCENARIOS)], args.frames)
    for i, seq in enumerate(test_seqs):
        synth(binary, seq, 9000 + i, SCENARIOS[i % len(SCENARIOS)], args.frames)
    print(f"clips rendered ({time.time() - t0:.0f} s)", flush=True)
    sets = {}
    for name, extra in [("YT", []), ("YT_UF", ["--no-filter"])]:
        out = work / name
        subprocess.check_call([str(binary), "-q", "mine", *map(str, train_seqs), "--out", str(out), "--no-progress",
                               "--seed", str(args.seed), *extra], stdout=subprocess.DEVNULL)
        sets[name] = out / "index.csv"
    yt_images = sum(1 for l in sets["YT"].read_text().splitlines() if l.strip())
    sets["YT_UF-random"] = random_subset(work / "YT_UF", yt_images, args.seed)
    counts = {k: sum(1 for l in v.read_text().splitlines() if l.strip()) for k, v in sets.items()}
    print(f"mined ({time.time() - t0:.0f} s): {counts}", flush=True)
    shutil.rmtree(work / "test_synthetic", ignore_errors=True)
    shutil.rmtree(work / "test_real", ignore_errors=True)
    tests = {"synthetic (held-out scenes)": make_test_set("synthetic", synthetic_test_frames(test_seqs), work / "test_synthetic", 1),
             "real RGB-D (NYU, ICL, TUM)": make_test_set("real", real_test_frames(data), work / "test_real", 2)}
    rows = []
    for name, index in sets.items():
        model = work / f"model_{name}.dmd"
        subprocess.check_call([str(binary), "depth", "train", "--train", str(index), "--out", str(model), "--minutes",
                               str(args.minutes), "--seed", str(args.seed), "--no-progress"])
        row = {"training_set": name, "images": counts[name]}
        for tname, (tindex, n) in tests.items():
            r = json.loads(subprocess.check_output([str(binary), "depth", "eval", "--model", str(model), "--test", str(tindex), "--json"]))
            row[tname] = r["whdr"]
            row[tname + " pairs"] = r["pairs"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    rows.append({"training_set": "YT_Col", "images": None, "note": "not built yet (pycolmap two-view + BA)"})
    names = list(tests)
    md = ["| Training set | images | " + " | ".join(f"WHDR {n}" for n in names) + " |", "|---|---|" + "---|" * len(names)]
    for r in rows:
        cells = [f"{r[n]:.2f} %" if r.get(n) is not None else "—" for n in names]
        md.append(f"| {r['training_set']} | {r['images'] if r['images'] is not None else '—'} | " + " | ".join(cells) + " |")
    md.append("")
    md.append(f"{args.clips} training clips, {args.test_clips} test clips, {args.frames} frames each; "
              f"{args.minutes} min of training per set on this machine; {time.time() - t0:.0f} s in all.")
    text = "\n".join(md)
    print(text)
    (OUT / "table1.md").write_text(text + "\n")
    (OUT / "table1.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
