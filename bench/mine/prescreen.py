#!/usr/bin/env python3
"""Could a cheap pre-screen before SIFT save SIFT without losing a kept image (the throughput
issue's "spend SIFT only where it can pay")? Measured before building one.

Mines the clips of bench/mine/plan.py (the mining GT test's seven synthetic clips, the 640×360
bench clip, the real videos) with the default plan, `--no-filter --save-records`, scores every
reconstruction with the shipped model (kept = score ≥ τ), and computes for each reconstructed
pair what a pre-screen could see at 320 columns in ~1 ms: pyramidal Lucas–Kanade tracks of up to
400 corners (forward–backward checked), their median displacement ("flow"), and the residual of
a RANSAC homography ("parallax": median and 80th percentile). For each flow threshold it
prints the kept pairs a screen "drop the pair if flow < thr" would lose and the SIFT'd frames it
would save (a frame is saved only when every pair of it is dropped). Pairs that failed before
reconstruction (too few matches) have no record and are not counted.

Then the same for depthmine's own tracker (the miner's pre-screen since 0.6.0, `depthmine-bench
flow` on the same frames: its median and its 80th and 90th percentiles of the track lengths, on
pairs with ≥ 8 tracks), and for a screen without tracking, the normal flow
median(|I2 - I1| / |grad I|) on 80-column thumbnails.

Usage: python3 bench/mine/prescreen.py [--tau 5.61] [--seeds 0,1,2,3] [--thresholds 2,3,4,5]
       [--normal-thresholds ...] [--tables-only]
Writes bench/out/prescreen.{md,json}.
"""
import argparse
import collections
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build, ensure_venv, median  # noqa: E402
from plan import REAL, gt_clips, mine  # noqa: E402

WIDTH = 320


def decoded_frames(path, wanted):
    """The BGR frames `wanted` of a video (decode order, as depthmine counts), by index."""
    import cv2

    cap, out, k = cv2.VideoCapture(str(path)), {}, 0
    while k <= max(wanted):
        ok, f = cap.read()
        if not ok:
            break
        if k in wanted:
            out[k] = f
        k += 1
    return out


def grey_thumbnails(frames):
    """The BGR `frames` (by index) in grey, WIDTH columns."""
    import cv2

    out = {}
    for k, f in frames.items():
        g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)
        out[k] = cv2.resize(g, (WIDTH, round(g.shape[0] * WIDTH / g.shape[1])), interpolation=cv2.INTER_AREA)
    return out


def normal_flow(a, b, columns=80):
    """A screen without tracking: median |I2 - I1| / |grad I| on thumbnails of `columns` columns
    (the optical-flow constraint's normal flow), in px at WIDTH columns; NaN on flat images."""
    import cv2
    import numpy as np

    scale = a.shape[1] / columns
    size = (columns, round(a.shape[0] / scale))
    a, b = (cv2.GaussianBlur(cv2.resize(x, size, interpolation=cv2.INTER_AREA).astype(np.float32), (5, 5), 1.0)
            for x in (a, b))
    mean = (a + b) / 2
    grad = np.hypot(cv2.Sobel(mean, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(mean, cv2.CV_32F, 0, 1, ksize=3)) / 8
    textured = grad > 1.0
    if textured.sum() <= 50:
        return float("nan")
    return float(np.median(np.abs(b - a)[textured] / grad[textured]) * scale)


def screen(a, b):
    """What the pre-screen sees of a pair: tracks, median flow, homography residuals (px)."""
    import cv2
    import numpy as np

    row = {"normal_flow": normal_flow(a, b)}
    p = cv2.goodFeaturesToTrack(a, 400, 0.01, 7)
    if p is None or len(p) < 8:
        return {**row, "tracks": 0}
    q, st, _ = cv2.calcOpticalFlowPyrLK(a, b, p, None, winSize=(21, 21), maxLevel=3)
    back, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, q, None, winSize=(21, 21), maxLevel=3)
    good = (st[:, 0] == 1) & (st2[:, 0] == 1) & (np.linalg.norm((back - p)[:, 0], axis=1) < 1.0)
    p, q = p[good, 0], q[good, 0]
    row["tracks"] = int(len(p))
    if len(p) < 8:
        return row
    row["flow"] = float(np.median(np.linalg.norm(q - p, axis=1)))
    H, _ = cv2.findHomography(p, q, cv2.RANSAC, 1.0)
    if H is not None:
        res = np.linalg.norm(q - cv2.perspectiveTransform(p[None], H)[0], axis=1)
        row["parallax50"], row["parallax80"] = float(np.median(res)), float(np.percentile(res, 80))
    return row


def depthmine_flows(bin_dir, have, pairs, work):
    """depthmine's own tracker (the miner's pre-screen, `depthmine-bench flow`) on `pairs` of the
    BGR frames `have` (by index): per pair its median and 80th/90th percentile flow and tracks,
    px at 320 columns."""
    import cv2

    for k, f in have.items():
        cv2.imwrite(str(work / f"{k}.png"), f)
    pairs = [p for p in pairs if p[0] in have and p[1] in have]
    if not pairs:
        return {}
    images = [str(work / f"{k}.png") for p in pairs for k in p]
    out = subprocess.run([str(bin_dir / "depthmine-bench"), "flow", "1", *images], check=True,
                         capture_output=True, text=True).stdout.splitlines()
    return {p: json.loads(line) for p, line in zip(pairs, out)}


def pairs_of(bin_dir, out, videos, kind, tau, seed=0):
    """Every reconstructed pair of a `--no-filter --save-records` run of `videos`, screened."""
    by_id = {}
    for line in (out / "records.jsonl").read_text().splitlines():
        r = json.loads(line)
        by_id[r["video_id"]] = Path(r["video"])
    rows = []
    for records in sorted((out / "qanet-records").glob("*.jsonl")):
        if not records.read_text().strip():
            continue  # no pair of this video was reconstructed
        scored = records.with_suffix(".scored")
        r = subprocess.run([str(bin_dir / "depthmine"), "-q", "qanet", "score", "--data", str(records), "--out", str(scored)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"qanet score {records}: {r.stderr}")
        recs = [json.loads(l) for l in scored.read_text().splitlines()]
        video = by_id.get(records.stem) or next(v for v in videos if records.stem.startswith(Path(v).stem))
        frames = decoded_frames(video, {k for rec in recs for k in rec["frames"]})
        grey = grey_thumbnails(frames)
        work = out / "frames" / records.stem
        work.mkdir(parents=True, exist_ok=True)
        ours = depthmine_flows(bin_dir, frames, [tuple(rec["frames"]) for rec in recs], work)
        for rec in recs:
            i, j = rec["frames"]
            row = screen(grey[i], grey[j]) if i in grey and j in grey else {"tracks": 0}
            o = ours.get((i, j), {})
            row.update(kind=kind, video=Path(video).name, i=i, j=j, score=rec["qanet_score"],
                       kept=rec["qanet_score"] >= tau, seed=seed, ours_tracks=o.get("tracked", 0))
            for key, name in [("median_px", "ours_flow"), ("p80_px", "ours_p80"), ("p90_px", "ours_p90")]:
                if o.get(key) is not None and o.get("tracked", 0) >= 8:
                    row[name] = o[key]
            rows.append(row)
    return rows


def summary(rows, key, thresholds, groups):
    md = [f"| rows | pairs (kept by τ) | kept {key}: min / median | rejected {key}: median | "
          + " | ".join(f"{key} < {t}: kept lost, frames saved / SIFT'd" for t in thresholds) + " |",
          "|---|---|---|---|" + "---|" * len(thresholds)]
    for name, pick in groups:
        sel = [r for r in rows if pick(r)]
        if not sel:
            continue
        frames = collections.defaultdict(list)
        for r in sel:
            for f in (r["i"], r["j"]):
                frames[(r.get("seed", 0), r["video"], f)].append(r)
        value = lambda r: r.get(key, float("nan"))  # noqa: E731
        kept = [value(r) for r in sel if r["kept"] and value(r) == value(r)]
        rejected = [value(r) for r in sel if not r["kept"] and value(r) == value(r)]
        cells = []
        for t in thresholds:
            drop = lambda r: value(r) < t  # noqa: E731 (NaN: unscreenable pairs stay)
            lost = sum(1 for r in sel if r["kept"] and drop(r))
            saved = sum(1 for rs in frames.values() if all(drop(r) for r in rs))
            cells.append(f"{lost}, {saved} / {len(frames)}")
        md.append(f"| {name} | {len(sel)} ({sum(r['kept'] for r in sel)}) | "
                  f"{min(kept) if kept else float('nan'):.1f} / {median(kept):.1f} | {median(rejected):.1f} | "
                  + " | ".join(cells) + " |")
    return md


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tau", type=float, default=5.61, help="the shipped model's τ")
    ap.add_argument("--thresholds", default="2,3,4,5", help="median-flow thresholds, px at 320 columns")
    ap.add_argument("--normal-thresholds", default="1.5,2,2.5,3", help="normal-flow thresholds, px at 320 columns")
    ap.add_argument("--tables-only", action="store_true", help="the tables of the last run's prescreen.json")
    ap.add_argument("--seeds", default="0", help="mining seeds (comma-separated): more pairs per clip")
    args = ap.parse_args()
    ensure_venv()
    bin_dir = build()
    work = OUT / "prescreen"
    work.mkdir(parents=True, exist_ok=True)
    clips = [c[2] for c in gt_clips(bin_dir, OUT / "plan")]
    data = ROOT.parent / "shared" / "data" / "video"
    real = [data / n for n in REAL if (data / n).is_file()]
    if args.tables_only:
        rows = json.loads((OUT / "prescreen.json").read_text())
    else:
        rows = []
        for seed in [int(x) for x in args.seeds.split(",")]:
            for kind, videos in [("synthetic", clips), ("real", real)]:
                if videos:
                    out = work / f"{kind}-{seed}"
                    mine(bin_dir, ["--no-filter", "--save-records", "--seed", str(seed)], videos, out)
                    rows += pairs_of(bin_dir, out, videos, kind, args.tau, seed)
    groups = [
        ("synthetic GT clips + bench clip", lambda r: r["kind"] == "synthetic"),
        ("bench clip (synthetic_640x360)", lambda r: r["video"].startswith("synthetic_640x360")),
        ("real videos", lambda r: r["kind"] == "real"),
        ("bikes.mp4", lambda r: r["video"] == "bikes.mp4"),
    ]
    thresholds = [float(t) for t in args.thresholds.split(",")]
    md = summary(rows, "flow", thresholds, groups) + [""]
    for key in ("ours_flow", "ours_p80", "ours_p90"):
        md += summary(rows, key, thresholds, groups) + [""]
    md += summary(rows, "normal_flow", [float(t) for t in args.normal_thresholds.split(",")], groups)
    (OUT / "prescreen.md").write_text("\n".join(md) + "\n")
    (OUT / "prescreen.json").write_text(json.dumps(rows, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
