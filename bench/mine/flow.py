#!/usr/bin/env python3
"""The pre-screen's tracker side by side with OpenCV's on the same frame pairs: depthmine's sparse
flow (`depthmine-bench flow`: Shi–Tomasi corners and pyramidal Lucas–Kanade both ways at 320
columns, the defaults of `depthmine_features::FlowOptions`) against cv2.goodFeaturesToTrack +
cv2.calcOpticalFlowPyrLK with the same corner count and spacing, window, pyramid and round-trip
check, one thread each. Pairs: every planned pair of bikes.mp4 and of the 640×360 bench clip (a
`mine --min-flow-px 0` run's manifest). Prints how well the statistic the screen judges by (the
80th percentile of the track lengths) agrees (and whether the two trackers put a pair on the
same side of the default 3 px threshold) and the time per pair
(two frames prepared + tracking; cv2's time excludes its grey conversion and resize, ours
includes them), medians and their ratio.

Usage: python3 bench/mine/flow.py [--reps 5] [--threshold 3]
Writes bench/out/flow.{md,json}.
"""
import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build, ensure_venv, median  # noqa: E402
from prescreen import decoded_frames  # noqa: E402
from run import make_synthetic_clip  # noqa: E402

WIDTH, CORNERS, RADIUS, LEVELS, DISTANCE, QUANTILE = 320, 50, 5, 3, 20, 0.8


def planned_pairs(bin_dir, clip, work):
    out = work / clip.stem
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([str(bin_dir / "depthmine"), "-q", "mine", str(clip), "--out", str(out), "--jobs", "1",
                    "--no-progress", "--min-flow-px", "0"], check=True, stdout=subprocess.DEVNULL)
    manifest = json.loads(next((out / "manifests").glob("*.json")).read_text())
    return [(p["first"], p["second"]) for p in manifest["stats"]["pairs"]]


def cv2_flow(a, b):
    """The QUANTILE of the track lengths (px at WIDTH; nearest rank, as the screen takes it) of
    cv2's tracker with depthmine's settings, and its seconds."""
    import cv2
    import numpy as np

    t = time.perf_counter()
    p = cv2.goodFeaturesToTrack(a, CORNERS, 0.01, DISTANCE)
    if p is None:
        return None, time.perf_counter() - t
    win, crit = (2 * RADIUS + 1, 2 * RADIUS + 1), (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 0.03)
    q, st, _ = cv2.calcOpticalFlowPyrLK(a, b, p, None, winSize=win, maxLevel=LEVELS, criteria=crit)
    back, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, q, None, winSize=win, maxLevel=LEVELS, criteria=crit)
    good = (st[:, 0] == 1) & (st2[:, 0] == 1) & (np.linalg.norm((back - p)[:, 0], axis=1) <= 1.0)
    flow = np.sort(np.linalg.norm((q - p)[good, 0], axis=1))
    value = float(flow[round((len(flow) - 1) * QUANTILE)]) if len(flow) else None
    return value, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threshold", type=float, default=3.0)
    args = ap.parse_args()
    ensure_venv()
    import cv2

    cv2.setNumThreads(1)
    bin_dir = build()
    work = OUT / "flow"
    work.mkdir(parents=True, exist_ok=True)
    (OUT / "mine").mkdir(parents=True, exist_ok=True)
    clips = [ROOT.parent / "shared" / "data" / "video" / "bikes.mp4", make_synthetic_clip(bin_dir, OUT / "mine")]
    rows = []
    for clip in clips:
        if not clip.is_file():
            print(f"skipping {clip}: absent")
            continue
        pairs = planned_pairs(bin_dir, clip, work)
        frames = decoded_frames(clip, {f for p in pairs for f in p})
        for k, f in frames.items():
            cv2.imwrite(str(work / f"{clip.stem}_{k}.png"), f)
        pairs = [p for p in pairs if p[0] in frames and p[1] in frames]
        images = [str(work / f"{clip.stem}_{k}.png") for p in pairs for k in p]
        ours = [json.loads(l) for l in subprocess.run(
            [str(bin_dir / "depthmine-bench"), "flow", str(args.reps), *images],
            check=True, capture_output=True, text=True).stdout.splitlines()]
        grey = {k: cv2.resize(cv2.cvtColor(f, cv2.COLOR_BGR2GRAY), (WIDTH, round(f.shape[0] * WIDTH / f.shape[1])),
                              interpolation=cv2.INTER_AREA) for k, f in frames.items()}
        for (i, j), o in zip(pairs, ours):
            runs = [cv2_flow(grey[i], grey[j]) for _ in range(args.reps)]
            rows.append({"clip": clip.name, "i": i, "j": j, "depthmine_px": o["p80_px"], "cv2_px": runs[0][0],
                         "depthmine_ms": 2 * o["prepare_ms"] + o["track_ms"],
                         "cv2_ms": 1e3 * median([r[1] for r in runs])})
    md = ["| clip | pairs | both measured | median abs. difference of the 80th percentiles, px | same side of "
          f"{args.threshold:g} px | depthmine ms per pair | cv2 ms per pair | cv2 / depthmine |",
          "|---|---|---|---|---|---|---|---|"]
    for clip in dict.fromkeys(r["clip"] for r in rows):
        sel = [r for r in rows if r["clip"] == clip]
        both = [r for r in sel if r["depthmine_px"] is not None and r["cv2_px"] is not None]
        side = sum((r["depthmine_px"] < args.threshold) == (r["cv2_px"] < args.threshold) for r in both)
        ours_ms, cv_ms = median([r["depthmine_ms"] for r in sel]), median([r["cv2_ms"] for r in sel])
        md.append(f"| {clip} | {len(sel)} | {len(both)} | {median([abs(r['depthmine_px'] - r['cv2_px']) for r in both]):.2f} | "
                  f"{side} / {len(both)} | {ours_ms:.2f} | {cv_ms:.2f} | {cv_ms / ours_ms:.2f} |")
    (OUT / "flow.md").write_text("\n".join(md) + "\n")
    (OUT / "flow.json").write_text(json.dumps(rows, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
