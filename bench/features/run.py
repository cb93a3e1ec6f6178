#!/usr/bin/env python3
"""Features benchmark: SIFT time per frame (640×360 and 640×480, 1 and 2 threads) for
depthmine's OpenCV and kornia backends beside cv2.SIFT and pycolmap's CPU SIFT; matching
time per pair beside cv2.BFMatcher; and the number of *correct* matches on Middlebury
Motorcycle and Cones (within 2 px of the GT disparity correspondence) beside cv2.SIFT +
BFMatcher with the same ratio test and with cv2's default options; and, on large real frames
(apple.mp4 1296×720, kitti07.mp4 1226×370), the fundamental-matrix inliers of `depthmine
reconstruct` with its default keypoint cap against an uncapped run and the old cap (4096
strongest). Same images, same run, medians.

Usage: python3 bench/features/run.py [--reps R] [--parts extraction,matching,correct,cap]
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import OUT, ROOT, build, ensure_venv, median, timed  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
CONTRAST = 0.02  # depthmine's default (COLMAP's peak threshold in OpenCV units)
MAX_FEATURES = 4096
RATIO = 0.8


def frames():
    """640×480 frames from the RGB-D sets, and 640×360 centre crops of them (written once)."""
    import cv2

    full = [DATA / "rgbd/nyu_kinect_5/color" / f"{i}.png" for i in (1, 3, 5)]
    full += [DATA / "rgbd/icl_nuim_5/color" / f"{i}.png" for i in (1, 4)]
    full += [DATA / "rgbd/tum_fr2_pair" / f"rgb_{i}.png" for i in (1, 2)]
    crops = []
    cdir = OUT / "features_crops"
    cdir.mkdir(parents=True, exist_ok=True)
    for p in full:
        img = cv2.imread(str(p))
        out = cdir / f"{p.parent.name}_{p.stem}_640x360.png"
        cv2.imwrite(str(out), img[60:420])
        crops.append(out)
    return {"640x480": full, "640x360": crops}


def cv_sift(default=False):
    import cv2

    if default:
        return cv2.SIFT_create()
    return cv2.SIFT_create(nfeatures=MAX_FEATURES, contrastThreshold=CONTRAST)


def time_cv2(paths, threads, reps):
    import cv2

    cv2.setNumThreads(threads)
    sift = cv_sift()
    rows = []
    for p in paths:
        g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        t, (kp, _) = timed(lambda: sift.detectAndCompute(g, None), reps)
        rows.append({"median_ms": t, "keypoints": len(kp)})
    return rows


def time_pycolmap(paths, threads, reps):
    import cv2
    import pycolmap

    opts = pycolmap.FeatureExtractionOptions()
    opts.num_threads = threads
    opts.sift.max_num_features = MAX_FEATURES
    sift = pycolmap.Sift(opts, pycolmap.Device.cpu)
    rows = []
    for p in paths:
        g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE).astype("float32") / 255.0
        t, (kp, _) = timed(lambda: sift.extract(g), reps)
        rows.append({"median_ms": t, "keypoints": len(kp)})
    return rows


def time_depthmine(bench, backend, paths, threads, reps):
    out = subprocess.check_output([str(bench), "features", backend, str(threads), str(reps), *map(str, paths)])
    return [json.loads(line) for line in out.decode().splitlines()]


def read_pfm(path):
    import numpy as np

    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    assert kind == b"Pf"
    return np.flipud(data[: w * h].reshape(h, w))


def count_correct(x1, x2, disp):
    """(with GT, correct) over matches x1 → x2 (N×2 arrays)."""
    import numpy as np

    h, w = disp.shape
    xi = np.clip(np.round(x1[:, 0]).astype(int), 0, w - 1)
    yi = np.clip(np.round(x1[:, 1]).astype(int), 0, h - 1)
    d = disp[yi, xi]
    known = np.isfinite(d)
    ok = known & (np.abs(x1[:, 0] - d - x2[:, 0]) <= 2) & (np.abs(x1[:, 1] - x2[:, 1]) <= 2)
    return int(known.sum()), int(ok.sum())


def cv2_matches(img1, img2, mutual, default=False):
    """cv2.SIFT + BFMatcher knn ratio test (optionally mutual), points in depthmine's pixel
    convention; `default`: cv2.SIFT_create() with its own defaults (no cap, contrast 0.04)."""
    import cv2
    import numpy as np

    sift = cv_sift(default)
    g1, g2 = (cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in (img1, img2))
    k1, d1 = sift.detectAndCompute(g1, None)
    k2, d2 = sift.detectAndCompute(g2, None)
    bf = cv2.BFMatcher(cv2.NORM_L2)
    fwd = bf.knnMatch(d1, d2, k=2)
    back = {m[0].queryIdx: m[0].trainIdx for m in bf.knnMatch(d2, d1, k=1)} if mutual else None
    keep = [m[0] for m in fwd if len(m) == 2 and m[0].distance < RATIO * m[1].distance and (not mutual or back.get(m[0].trainIdx) == m[0].queryIdx)]
    # cv2 keypoints sit 0.25 px right/down of the pixel-centre convention (2× upsampling).
    x1 = np.array([k1[m.queryIdx].pt for m in keep]) - 0.25
    x2 = np.array([k2[m.trainIdx].pt for m in keep]) - 0.25
    return x1, x2, (len(k1), len(k2))


def time_cv2_matching(img1, img2, threads, reps):
    import cv2

    cv2.setNumThreads(threads)
    sift = cv_sift()
    g1, g2 = (cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in (img1, img2))
    _, d1 = sift.detectAndCompute(g1, None)
    _, d2 = sift.detectAndCompute(g2, None)
    bf = cv2.BFMatcher(cv2.NORM_L2)
    t, _ = timed(lambda: (bf.knnMatch(d1, d2, k=2), bf.knnMatch(d2, d1, k=1)), reps)
    return t, (len(d1), len(d2))


LARGE_PAIRS = [("apple", 0, 6), ("apple", 20, 28), ("apple", 35, 42), ("kitti07", 0, 3), ("kitti07", 60, 63),
               ("kitti07", 120, 123)]


def video_frame(name, index):
    """Frame `index` of shared/data/video/NAME.mp4 at full size, as PNG (bit-exact conversion)."""
    out = OUT / "features_frames" / f"{name}_{index}.png"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        subprocess.check_call(["ffmpeg", "-v", "error", "-y", "-i", str(DATA / "video" / f"{name}.mp4"),
                               "-vf", f"select=eq(n\\,{index})", "-vframes", "1",
                               "-sws_flags", "bitexact+accurate_rnd+full_chroma_int", str(out)])
    return out


def part_extraction(args, bench, result, lines):
    sets = frames()
    lines += ["### SIFT time per frame (median over frames of the per-frame median of "
              f"{args.reps} runs; contrast threshold {CONTRAST}, at most {MAX_FEATURES} keypoints)", "",
              "| size | threads | method | ms / frame | × cv2.SIFT | keypoints |", "|---|---|---|---|---|---|"]
    for size, paths in sets.items():
        for threads in (1, 2):
            rows = {
                "cv2.SIFT": time_cv2(paths, threads, args.reps),
                "depthmine opencv": time_depthmine(bench, "opencv", paths, threads, args.reps),
                "depthmine kornia": time_depthmine(bench, "kornia", paths, threads, max(1, args.reps // 2)),
                "pycolmap SIFT (CPU)": time_pycolmap(paths, threads, args.reps),
            }
            base = median([r["median_ms"] for r in rows["cv2.SIFT"]])
            for name, rs in rows.items():
                t = median([r["median_ms"] for r in rs])
                kp = median([r["keypoints"] for r in rs])
                result["extraction"].append({"size": size, "threads": threads, "method": name, "ms": t, "keypoints": kp})
                lines.append(f"| {size} | {threads} | {name} | {t:.1f} | {t / base:.2f} | {kp:.0f} |")
    lines.append("")


PAIRS = {
    "motorcycle": (DATA / "stereo/motorcycle/im0.png", DATA / "stereo/motorcycle/im1.png"),
    "cones": (DATA / "stereo/cones/im0.png", DATA / "stereo/cones/im1.png"),
    "nyu 1-2": (DATA / "rgbd/nyu_kinect_5/color/1.png", DATA / "rgbd/nyu_kinect_5/color/2.png"),
}


def part_matching(args, bench, result, lines):
    lines += ["### Matching time per pair (ratio test + mutual check; both directions)", "",
              "| pair | threads | keypoints | depthmine ms | cv2.BFMatcher ms | × cv2 |", "|---|---|---|---|---|---|"]
    for name, (a, b) in PAIRS.items():
        for threads in (1, 2):
            ours = json.loads(subprocess.check_output([str(bench), "matching", str(threads), str(args.reps), str(a), str(b)]))
            theirs, kps = time_cv2_matching(a, b, threads, args.reps)
            result["matching"].append({"pair": name, "threads": threads, "depthmine_ms": ours["median_ms"], "cv2_ms": theirs})
            lines.append(f"| {name} | {threads} | {ours['keypoints'][0]}+{ours['keypoints'][1]} (cv2 {kps[0]}+{kps[1]}) | "
                         f"{ours['median_ms']:.1f} | {theirs:.1f} | {ours['median_ms'] / theirs:.2f} |")
    lines.append("")


def part_correct(args, cli, result, lines):
    import numpy as np

    lines += [f"### Correct matches (within 2 px of the GT disparity; ratio {RATIO})", "",
              "| pair | method | matches | with GT | correct | % correct | correct × cv2 default |",
              "|---|---|---|---|---|---|---|"]
    for name in ("motorcycle", "cones"):
        a, b = PAIRS[name]
        disp = read_pfm(DATA / "stereo" / name / "disp0.pfm")
        rows = {}
        # depthmine's own SIFT code (the default) and OpenCV's, on the same pair.
        for label, flags in (("depthmine default (ratio + mutual + max distance)", []),
                             ("depthmine `--sift-code opencv`", ["--sift-code", "opencv"])):
            mfile = OUT / f"features_{name}_matches.json"
            subprocess.check_call([str(cli), "match", str(a), str(b), "--out", str(mfile), *flags])
            m = np.array(json.loads(mfile.read_text())["matches"], dtype=float).reshape(-1, 4)
            rows[label] = (m[:, :2], m[:, 2:])
        for mutual in (False, True):
            x1, x2, _ = cv2_matches(a, b, mutual)
            rows["cv2.SIFT (our parameters) + BFMatcher ratio" + (" + mutual" if mutual else "")] = (x1, x2)
        x1, x2, _ = cv2_matches(a, b, False, default=True)
        rows["cv2.SIFT default + BFMatcher ratio"] = (x1, x2)
        base = count_correct(*rows["cv2.SIFT default + BFMatcher ratio"], disp)[1]
        for method, (x1, x2) in rows.items():
            known, ok = count_correct(x1, x2, disp)
            result["correct"].append({"pair": name, "method": method, "matches": len(x1), "with_gt": known, "correct": ok})
            lines.append(f"| {name} | {method} | {len(x1)} | {known} | {ok} | {100 * ok / max(known, 1):.1f} | {ok / base:.3f} |")
    lines.append("")


def part_cap(args, cli, result, lines):
    lines += ["### Keypoint cap on large real frames (F inliers of `depthmine reconstruct`)", "",
              "| pair | size | keypoints default | inliers default | inliers uncapped | default / uncapped | "
              "inliers old cap (4096 strongest) | old / uncapped |", "|---|---|---|---|---|---|---|---|"]
    variants = {"default": [], "uncapped": ["--max-features", "100000000"],
                "old": ["--fixed-cap", "--cap-order", "strongest"]}
    for name, i, j in LARGE_PAIRS:
        a, b = video_frame(name, i), video_frame(name, j)
        r = {}
        for v, flags in variants.items():
            out = subprocess.run([str(cli), "reconstruct", str(a), str(b), "--json", *flags], capture_output=True, text=True)
            r[v] = json.loads(out.stdout) if out.stdout.strip() else {}
        n = {v: len(x.get("inliers", [])) for v, x in r.items()}
        size = f"{r['default'].get('width')}×{r['default'].get('height')}"
        kps = "+".join(str(k) for k in r["default"].get("num_keypoints", []))
        result.setdefault("cap", []).append({"pair": f"{name} {i}-{j}", "inliers": n, "keypoints": r["default"].get("num_keypoints")})
        lines.append(f"| {name} {i}-{j} | {size} | {kps} | {n['default']} | {n['uncapped']} | "
                     f"{n['default'] / max(n['uncapped'], 1):.3f} | {n['old']} | {n['old'] / max(n['uncapped'], 1):.3f} |")
    lines.append("")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--parts", default="extraction,matching,correct,cap")
    args = ap.parse_args()
    ensure_venv()
    parts = args.parts.split(",")
    release = build()
    bench, cli = release / "depthmine-bench", release / "depthmine"
    lines = []
    result = {"extraction": [], "matching": [], "correct": []}
    if "extraction" in parts:
        part_extraction(args, bench, result, lines)
    if "matching" in parts:
        part_matching(args, bench, result, lines)
    if "correct" in parts:
        part_correct(args, cli, result, lines)
    if "cap" in parts:
        part_cap(args, cli, result, lines)
    md = "\n".join(lines)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "features.md").write_text(md + "\n")
    (OUT / "features.json").write_text(json.dumps(result, indent=1))
    print(md)


if __name__ == "__main__":
    main()
