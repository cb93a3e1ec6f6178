#!/usr/bin/env python3
"""Pair plans side by side: what each plan costs (frames SIFT'd, CPU) and what it yields (images
written, their GT agreement), filtered by τ and with --no-filter, in the same run.

Inputs: the mining GT test's seven synthetic clips (the recipe of crates/depthmine-cli/tests/
mine_cli.rs: 60 frames, 25 fps, libx264 CRF 16, bit-exact), the 640×360 clip of bench/mine/run.py
(both with GT depth: agreement = share of written point pairs whose order the GT depth maps
confirm, as the mining GT test counts it) and the real videos of ../shared/data/video (no GT:
frames, images and CPU only). CPU = user + system of the `depthmine mine --jobs 1` process.

Usage: python3 bench/mine/plan.py [--plan NAME=FLAGS ...] [--filtered-only]
Default plans: `former` (stride 1, one pair per 6 frames, gaps 4–20: the plan before
2026-12-18) and `default` (no flags). Writes bench/out/plan.{md,json}.
"""
import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build, ensure_venv  # noqa: E402
from run import make_synthetic_clip  # noqa: E402

GT_CLIPS = [(21, "general"), (22, "forward"), (23, "moving_objects"), (51, "large_moving_object"),
            (52, "repetitive_texture"), (51, "low_texture"), (52, "tiny_baseline")]
REAL = ["bikes.mp4", "kitti07.mp4", "solidWhiteRight.mp4", "cut3r_hotel.mp4", "apple.mp4", "tree.avi",
        "carphone_pristine.mp4", "cut3r_room_13"]
FORMER = "--frame-stride 1 --frames-per-pair 6 --gap 4:20"


def gt_clips(bin_dir, work):
    """(video file name, its RGB-D sequence, the video) of every clip with GT depth."""
    clips = []
    for seed, scenario in GT_CLIPS:
        seq, video = work / f"{scenario}-seq", work / f"{scenario}.mp4"
        if not video.exists():
            subprocess.check_call([str(bin_dir / "depthmine"), "-q", "synth", "--out", str(seq), "--seed", str(seed),
                                   "--frames", "60", "--scenario", scenario], stdout=subprocess.DEVNULL)
            subprocess.check_call(["ffmpeg", "-v", "error", "-y", "-framerate", "25", "-i", str(seq / "rgb" / "%04d.png"),
                                   "-c:v", "libx264", "-crf", "16", "-pix_fmt", "yuv420p", "-threads", "1",
                                   "-sws_flags", "bitexact+accurate_rnd+full_chroma_int", str(video)])
        clips.append((video.name, seq, video))
    (OUT / "mine").mkdir(parents=True, exist_ok=True)
    bench_clip = make_synthetic_clip(bin_dir, OUT / "mine")
    clips.append((bench_clip.name, OUT / "mine" / "synthetic_seq", bench_clip))
    return clips


def mine(bin_dir, flags, videos, out):
    """Mines `videos` into `out`; CPU seconds and the summed manifest stats."""
    shutil.rmtree(out, ignore_errors=True)
    proc = subprocess.Popen([str(bin_dir / "depthmine"), "-q", "mine", "--out", str(out), "--jobs", "1", "--no-progress",
                             *flags, *map(str, videos)], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        raise SystemExit(f"depthmine mine {' '.join(flags)} failed ({status})")
    stats = {"frames": 0, "pairs": 0, "kept": 0, "images": 0}
    for path in glob.glob(str(out / "manifests" / "*.json")):
        m = json.loads(Path(path).read_text())["stats"]
        stats["frames"] += m["frames_with_features"]
        stats["pairs"] += m["pairs_planned"]
        stats["kept"] += m["kept"]
        stats["images"] += m["images"]
    stats["cpu_s"] = usage.ru_utime + usage.ru_stime
    return stats


def gt_agreement(out, clips):
    """(agreeing, compared) point pairs of a dataset against the GT depth of `clips`."""
    import cv2
    import numpy as np

    agree = total = 0
    for line in (out / "records.jsonl").read_text().splitlines():
        r = json.loads(line)
        _, seq, _ = next(c for c in clips if r["video"].endswith(c[0]))
        names = [l.split()[1] for l in (seq / "depth.txt").read_text().splitlines() if not l.startswith("#")]
        depth = cv2.imread(str(seq / names[r["frame"]]), cv2.IMREAD_UNCHANGED).astype(np.float64) / 5000.0
        h, w = depth.shape
        a = np.load(out / r["annotation_path"])

        def at(y, x):
            xi = np.clip(np.round(x * w - 0.5).astype(int), 0, w - 1)
            yi = np.clip(np.round(y * h - 0.5).astype(int), 0, h - 1)
            return depth[yi, xi]

        za, zb = at(a[0], a[1]), at(a[2], a[3])
        valid = (za > 0) & (zb > 0) & (za != zb)
        agree += int((((za > zb) == (a[4] > 0)) & valid).sum())
        total += int(valid.sum())
    return agree, total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plan", action="append", default=[], help="NAME=FLAGS (mine flags; repeatable)")
    ap.add_argument("--filtered-only", action="store_true",
                    help="no --no-filter runs (e.g. for plans with --keep-top-fraction, which refuses it)")
    args = ap.parse_args()
    ensure_venv()
    plans = [p.split("=", 1) for p in args.plan] or [["former", FORMER], ["default", ""]]
    bin_dir = build()
    work = OUT / "plan"
    work.mkdir(parents=True, exist_ok=True)
    clips = gt_clips(bin_dir, work)
    data = ROOT.parent / "shared" / "data" / "video"
    real = [data / n for n in REAL if (data / n).exists()]
    if not real:
        print(f"real videos skipped: {data} not found")
    rows = []
    for name, flags in plans:
        for filtered in (True,) if args.filtered_only else (True, False):
            f = flags.split() + ([] if filtered else ["--no-filter"])
            synth = mine(bin_dir, f, [c[2] for c in clips], work / "ds")
            synth["agree"], synth["compared"] = gt_agreement(work / "ds", clips)
            row = {"plan": name, "flags": flags, "filtered": filtered, "synthetic": synth}
            if real:
                row["real"] = mine(bin_dir, f, real, work / "ds_real")
            rows.append(row)
            s = row["synthetic"]
            print(f"{name:10} {'τ' if filtered else 'no filter':9} synthetic: {s['frames']} frames, {s['images']} images, "
                  f"{100 * s['agree'] / max(s['compared'], 1):.2f} % of {s['compared']} pairs agree, {s['cpu_s']:.1f} CPU s"
                  + (f"; real: {row['real']['frames']} frames, {row['real']['images']} images, {row['real']['cpu_s']:.1f} CPU s"
                     if real else ""), flush=True)
    md = ["| plan | filter | synthetic frames SIFT'd | images | GT agreement | CPU s | real frames SIFT'd | images | CPU s |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s, q = r["synthetic"], r.get("real", {})
        md.append(f"| {r['plan']} (`{r['flags'] or 'defaults'}`) | {'τ' if r['filtered'] else 'none'} | {s['frames']} | "
                  f"{s['images']} | {100 * s['agree'] / max(s['compared'], 1):.2f} % of {s['compared']} | {s['cpu_s']:.1f} | "
                  f"{q.get('frames', '–')} | {q.get('images', '–')} | {q.get('cpu_s', float('nan')):.1f} |")
    (OUT / "plan.md").write_text("\n".join(md) + "\n")
    (OUT / "plan.json").write_text(json.dumps(rows, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
