#!/usr/bin/env python3
"""Mining throughput: `depthmine mine` on one core beside the same frames and frame pairs pushed
through pycolmap (SIFT extraction, matching of the same pairs, two-view geometry and pose,
triangulation of the inliers), in the same run, one thread each.

Inputs: ../shared/data/video/bikes.mp4 and a 640×360 synthetic clip (`depthmine synth`, encoded
with the ffmpeg CLI). Throughput = video seconds per CPU second (user + system of the whole
`depthmine mine` process; the pycolmap side is timed per stage with time.process_time).
Prints medians over --reps runs and writes bench/out/mine.{md,json}.

Usage: python3 bench/mine/run.py [--reps 3] | --memory (peak RSS of mine on apple.mp4 looped to 1 and 10 minutes)
pycolmap comes from PyPI into bench/.venv (created here); it is never a product dependency.
"""
import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import OUT, ROOT, build, ensure_venv, median  # noqa: E402


def make_synthetic_clip(bin_dir, work):
    clip = work / "synthetic_640x360.mp4"
    if clip.exists():
        return clip
    seq = work / "synthetic_seq"
    shutil.rmtree(seq, ignore_errors=True)
    subprocess.check_call([str(bin_dir / "depthmine"), "-q", "synth", "--out", str(seq), "--seed", "77",
                           "--frames", "150", "--size", "640x360", "--scenario", "general"], stdout=subprocess.DEVNULL)
    subprocess.check_call(["ffmpeg", "-v", "error", "-y", "-framerate", "30", "-i", str(seq / "rgb" / "%04d.png"),
                           "-c:v", "libx264", "-crf", "18", "-pix_fmt", "yuv420p",
                           # the same clip on every CPU and run: bit-exact RGB→YUV, one x264 thread
                           "-threads", "1", "-sws_flags", "bitexact+accurate_rnd+full_chroma_int", str(clip)])
    return clip


def duration_s(path):
    out = subprocess.check_output(["ffprobe", "-v", "error", "-show_entries", "format=duration", "-of", "csv=p=0", str(path)])
    return float(out.decode().strip())


def run_depthmine(bin_dir, clip, work):
    out = work / "ds"
    shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.check_call([str(bin_dir / "depthmine"), "-q", "mine", str(clip), "--out", str(out), "--jobs", "1",
                           "--no-progress"], stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    manifest = json.loads(next((out / "manifests").glob("*.json")).read_text())
    return {"cpu_s": cpu, "wall_s": wall, "manifest": manifest}


def run_pycolmap(clip, manifest):
    import cv2
    import numpy as np
    import pycolmap

    cv2.setNumThreads(1)
    s = manifest["stats"]
    w, h = s["width"], s["height"]
    # The pairs depthmine reconstructed: its pre-screen's drops are not redone (their cost is
    # in depthmine's time, its saving is the point of the screen).
    screened = {(p["first"], p["second"]) for p in s.get("screened_out", [])}
    pairs = [(p["first"], p["second"]) for p in s["pairs"] if (p["first"], p["second"]) not in screened]
    needed = sorted({f for p in pairs for f in p})
    t0 = time.process_time()
    cap = cv2.VideoCapture(str(clip))
    frames, k = {}, 0
    while True:
        ok, f = cap.read()
        if not ok:
            break
        if k in needed:
            if (f.shape[1], f.shape[0]) != (w, h):
                f = cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA)
            frames[k] = np.ascontiguousarray(cv2.cvtColor(f, cv2.COLOR_BGR2GRAY))
        k += 1
    decode = time.process_time() - t0
    opts = pycolmap.FeatureExtractionOptions()
    opts.num_threads = 1
    opts.sift.max_num_features = 4096
    opts.sift.first_octave = 0  # as depthmine mine's default
    extractor = pycolmap.FeatureExtractor.create(opts, pycolmap.Device.cpu)
    t0 = time.process_time()
    feats = {k: extractor.extract_from_uint8_array(g) for k, g in frames.items()}
    sift = time.process_time() - t0
    points = {k: np.array([[p.x, p.y] for p in kp], dtype=np.float64).reshape(-1, 2) for k, (kp, _) in feats.items()}
    mopts = pycolmap.FeatureMatchingOptions()
    mopts.num_threads = 1
    matcher = pycolmap.FeatureMatcher.create(mopts, pycolmap.Device.cpu)
    cam = pycolmap.Camera(model="SIMPLE_PINHOLE", width=w, height=h, params=[1.2 * max(w, h), w / 2, h / 2])
    gopts = pycolmap.TwoViewGeometryOptions()
    match_t = geom_t = tri_t = 0.0
    reconstructed = triangulated = 0
    for a, b in pairs:
        t0 = time.process_time()
        m = matcher.match(feats[a][0], feats[a][1], feats[b][0], feats[b][1])
        match_t += time.process_time() - t0
        if len(m) < 30:
            continue
        t0 = time.process_time()
        g = pycolmap.estimate_two_view_geometry(cam, points[a], cam, points[b], m, gopts)
        ok = len(g.inlier_matches) >= 8 and pycolmap.estimate_two_view_geometry_pose(cam, points[a], cam, points[b], g)
        geom_t += time.process_time() - t0
        if not ok:
            continue
        reconstructed += 1
        t0 = time.process_time()
        cam1 = np.hstack([np.eye(3), np.zeros((3, 1))])
        cam2 = g.cam2_from_cam1.matrix()
        for i, j in g.inlier_matches:
            x1 = cam.cam_from_img(points[a][i])
            x2 = cam.cam_from_img(points[b][j])
            if pycolmap.triangulate_point(cam1, cam2, x1, x2) is not None:
                triangulated += 1
        tri_t += time.process_time() - t0
    return {"decode_s": decode, "sift_s": sift, "matching_s": match_t, "two_view_s": geom_t,
            "triangulation_s": tri_t, "cpu_s": decode + sift + match_t + geom_t + tri_t,
            "frames": len(frames), "pairs": len(pairs), "reconstructed": reconstructed, "points": triangulated}


def looped_clip(source, minutes, work):
    """`source` looped to `minutes` minutes (H.264, one encoder thread), made once."""
    out = work / f"{source.stem}_{minutes}min.mp4"
    if not out.exists():
        loops = max(1, round(60 * minutes / duration_s(source)))
        subprocess.check_call(["ffmpeg", "-v", "error", "-y", "-stream_loop", str(loops - 1), "-i", str(source),
                               "-c:v", "libx264", "-crf", "20", "-preset", "veryfast", "-threads", "1", str(out)])
    return out


def peak_rss(bin_dir, clip, work):
    """Peak resident memory (MiB) and wall time of one `mine` run on `clip` (GNU time)."""
    out = work / "ds_memory"
    shutil.rmtree(out, ignore_errors=True)
    r = subprocess.run(["/usr/bin/time", "-v", str(bin_dir / "depthmine"), "-q", "mine", str(clip), "--out", str(out),
                        "--no-progress"], capture_output=True, text=True, check=True)
    kb = next(int(line.split()[-1]) for line in r.stderr.splitlines() if "Maximum resident set size" in line)
    cpu = sum(float(line.split()[-1]) for line in r.stderr.splitlines()
              if "User time (seconds)" in line or "System time (seconds)" in line)
    manifest = json.loads(next((out / "manifests").glob("*.json")).read_text())
    return {"peak_rss_mib": kb / 1024, "cpu_s": cpu, "frames": manifest["stats"]["frames_decoded"],
            "pairs": manifest["stats"]["pairs_planned"], "images": manifest["stats"]["images"],
            "total_s": manifest["stats"]["timings_ms"]["total"] / 1e3}


def memory(bin_dir, work, data):
    """Peak RSS on a real 1296×720 clip looped to 1 and 10 minutes: must not grow with length."""
    source = data / "video" / "apple.mp4"
    if not source.exists():
        print(f"skipped the memory check: {source} not found")
        return
    rows = {m: peak_rss(bin_dir, looped_clip(source, m, work), work) for m in (1, 10)}
    md = ["| clip | frames | pairs planned | images | mine wall s | CPU s | peak RSS MiB |",
          "|---|---|---|---|---|---|---|"]
    for m, r in rows.items():
        md.append(f"| apple.mp4 looped to {m} min (1296×720) | {r['frames']} | {r['pairs']} | {r['images']} | "
                  f"{r['total_s']:.1f} | {r['cpu_s']:.1f} | {r['peak_rss_mib']:.0f} |")
    ratio = rows[10]["peak_rss_mib"] / rows[1]["peak_rss_mib"]
    md.append(f"\n10 min / 1 min peak RSS: {ratio:.3f}")
    text = "\n".join(md)
    print(text)
    (OUT / "mine_memory.md").write_text(text + "\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--memory", action="store_true", help="only the peak-RSS check on 1- and 10-minute 720p clips")
    args = ap.parse_args()
    if args.memory:
        bin_dir = build()
        work = OUT / "mine"
        work.mkdir(parents=True, exist_ok=True)
        memory(bin_dir, work, Path(os.environ.get("DEPTHMINE_SHARED_DATA", ROOT.parent / "shared" / "data")))
        return
    ensure_venv()
    bin_dir = build()
    work = OUT / "mine"
    work.mkdir(parents=True, exist_ok=True)
    data = Path(os.environ.get("DEPTHMINE_SHARED_DATA", ROOT.parent / "shared" / "data"))
    clips = [("bikes.mp4 (640×272, 10 s, 6 shots)", data / "video" / "bikes.mp4"),
             ("synthetic 640×360 (5 s)", make_synthetic_clip(bin_dir, work))]
    rows = []
    for name, clip in clips:
        if not clip.exists():
            print(f"skipped {name}: {clip} not found")
            continue
        dur = duration_s(clip)
        dm = [run_depthmine(bin_dir, clip, work) for _ in range(args.reps)]
        manifest = dm[-1]["manifest"]
        pc = [run_pycolmap(clip, manifest) for _ in range(args.reps)]
        t = manifest["stats"]["timings_ms"]
        row = {
            "clip": name, "video_s": dur, "frames_sift": manifest["stats"]["frames_with_features"],
            "pairs": manifest["stats"]["pairs_planned"], "images": manifest["stats"]["images"],
            "depthmine_cpu_s": median([r["cpu_s"] for r in dm]),
            "depthmine_stages_s": {k: v / 1e3 for k, v in t.items()},
            "pycolmap_cpu_s": median([r["cpu_s"] for r in pc]),
            "pycolmap_stages_s": {k: median([r[k] for r in pc]) for k in
                                  ["decode_s", "sift_s", "matching_s", "two_view_s", "triangulation_s"]},
            "pycolmap_reconstructed": pc[-1]["reconstructed"],
        }
        row["depthmine_x_realtime_per_core"] = dur / row["depthmine_cpu_s"]
        row["pycolmap_x_realtime_per_core"] = dur / row["pycolmap_cpu_s"]
        row["speedup_vs_pycolmap"] = row["pycolmap_cpu_s"] / row["depthmine_cpu_s"]
        rows.append(row)
        print(json.dumps(row, indent=1))
    md = ["| clip | frames SIFT'd / pairs | depthmine CPU s | × real time per core | pycolmap CPU s | × real time | pycolmap / depthmine |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['clip']} | {r['frames_sift']} / {r['pairs']} | {r['depthmine_cpu_s']:.2f} | "
                  f"{r['depthmine_x_realtime_per_core']:.2f} | {r['pycolmap_cpu_s']:.2f} | "
                  f"{r['pycolmap_x_realtime_per_core']:.2f} | {r['speedup_vs_pycolmap']:.2f} |")
    md.append("")
    md.append("| clip | stage | depthmine s | pycolmap s |")
    md.append("|---|---|---|---|")
    for r in rows:
        d, p = r["depthmine_stages_s"], r["pycolmap_stages_s"]
        for label, dk, pk in [("decode (depthmine: + shot detection)", None, "decode_s"),
                              ("pre-screen", "screen", None), ("SIFT", "features", "sift_s"),
                              ("matching", "matching", "matching_s"), ("two-view (+ triangulation in depthmine)", "two_view", "two_view_s"),
                              ("triangulation", None, "triangulation_s"), ("QANet scoring", "scoring", None), ("writing", "writing", None)]:
            dv = (d["shots"] + d["decode"]) if dk is None and label.startswith("decode") else (d.get(dk) if dk else None)
            pv = p.get(pk) if pk else None
            fmt = lambda v: "—" if v is None else f"{v:.3f}"
            md.append(f"| {r['clip']} | {label} | {fmt(dv)} | {fmt(pv)} |")
    text = "\n".join(md)
    print(text)
    (OUT / "mine.md").write_text(text + "\n")
    (OUT / "mine.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
