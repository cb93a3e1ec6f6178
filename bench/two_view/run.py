#!/usr/bin/env python3
"""Two-view benchmark: depthmine vs OpenCV USAC_MAGSAC (+ depthmine's focal search on its
inliers), PoseLib's shared-focal relative pose and pycolmap's two-view geometry, on the very
same synthetic correspondence sets (written by `depthmine-bench make-scenes`), in one run,
one thread each. Prints medians per motion type and writes bench/out/two_view.{md,json}.

Usage: python3 bench/two_view/run.py [--seeds-per-config K] [--reps R] [--noise-rows]
--noise-rows: only the throughput issue's rows (general motion, 1000 matches, 30 % outliers, each
noise level) and only depthmine and OpenCV MAGSAC + focal, so that many seeds per row are cheap;
it adds per-scene wins (in how many scenes depthmine's error is the smaller).
The anchors come from PyPI into bench/.venv (created here); they are never product dependencies.
"""
import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import OUT, build, ensure_venv, median, nanmean, sh, timed  # noqa: E402


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f]


def write_jsonl(path, rows):
    with open(path, "w") as f:
        for r in rows:
            f.write(json.dumps(r) + "\n")


def run_opencv(scenes, reps):
    import cv2
    import numpy as np

    cv2.setNumThreads(1)
    rows, times = [], {}
    for s in scenes:
        m = np.asarray(s["matches"], dtype=np.float64)
        fn = lambda: cv2.findFundamentalMat(m[:, :2], m[:, 2:], cv2.USAC_MAGSAC, 1.0, 0.9999, 10000)
        t, (F, mask) = timed(fn, reps)
        times[s["id"]] = t
        ok = F is not None and F.shape == (3, 3)
        rows.append({
            "id": s["id"],
            "fundamental": F.tolist() if ok else None,
            "inliers": [int(i) for i in np.flatnonzero(mask.ravel())] if ok else [],
        })
    return rows, times


def run_poselib(scenes, reps):
    import numpy as np
    import poselib

    out = []
    for s in scenes:
        m = np.asarray(s["matches"], dtype=np.float64)
        pp = np.array([(s["width"] - 1) / 2, (s["height"] - 1) / 2])
        fn = lambda: poselib.estimate_shared_focal_relative_pose(m[:, :2], m[:, 2:], pp, {"max_epipolar_error": 1.0}, {})
        t, (pair, info) = timed(fn, reps)
        inl = [i for i, b in enumerate(info["inliers"]) if b]
        out.append({
            "id": s["id"], "ok": len(inl) > 0, "time_ms": t, "inliers": inl,
            "rotation": pair.pose.R.tolist(), "translation": list(pair.pose.t), "focal_px": pair.camera1.focal(),
        })
    return out


def run_pycolmap(scenes, reps):
    import numpy as np
    import pycolmap

    out = []
    for s in scenes:
        w, h = s["width"], s["height"]
        # COLMAP puts (0, 0) at the top-left corner of the top-left pixel: shift by ½ px.
        m = np.asarray(s["matches"], dtype=np.float64) + 0.5
        prior = 1.2 * max(w, h)  # COLMAP's default focal when none is known
        cam = pycolmap.Camera(model="SIMPLE_PINHOLE", width=w, height=h, params=[prior, w / 2, h / 2])
        idx = np.stack([np.arange(len(m)), np.arange(len(m))], axis=1).astype(np.uint32)
        opts = pycolmap.TwoViewGeometryOptions()
        opts.ransac.max_error = 1.0
        opts.compute_relative_pose = True
        fn = lambda: pycolmap.estimate_two_view_geometry(cam, m[:, :2], cam, m[:, 2:], idx, opts)
        t, g = timed(fn, reps)
        inl = sorted(int(i) for i in np.asarray(g.inlier_matches)[:, 0]) if len(g.inlier_matches) else []
        pose = g.cam2_from_cam1
        out.append({
            "id": s["id"], "ok": len(inl) > 0, "time_ms": t, "inliers": inl,
            "rotation": pose.rotation.matrix().tolist(), "translation": list(pose.translation), "focal_px": prior,
        })
    return out


ANCHORS = {"poselib": lambda scenes, reps: run_poselib(scenes, reps), "pycolmap": lambda scenes, reps: run_pycolmap(scenes, reps)}


def worker(method, scenes_path, start, out_path, reps):
    """Child process: run one anchor from scene `start` on, one flushed line per scene."""
    scenes = read_jsonl(scenes_path)[start:]
    with open(out_path, "a") as f:
        for s in scenes:
            (r,) = ANCHORS[method]([s], reps)
            f.write(json.dumps(r) + "\n")
            f.flush()


def run_isolated(method, scenes_path, scenes, reps):
    """Runs an anchor in child processes so that a crash inside it (PoseLib aborts on some
    degenerate inputs) costs that one scene, recorded as a failure, and the rest goes on."""
    out_path = OUT / f"two_view_{method}.jsonl"
    out_path.unlink(missing_ok=True)
    done = 0
    while done < len(scenes):
        subprocess.call([sys.executable, __file__, "--worker", method, str(scenes_path), str(done), str(out_path), str(reps)],
                        stderr=subprocess.DEVNULL)
        rows = read_jsonl(out_path) if out_path.exists() else []
        if len(rows) < len(scenes):
            # The child died on scene len(rows): record it and go on after it.
            s = scenes[len(rows)]
            print(f"{method}: crashed on {s['id']}; counted as a failure", file=sys.stderr)
            with open(out_path, "a") as f:
                f.write(json.dumps({"id": s["id"], "ok": False, "time_ms": float("nan"), "inliers": [],
                                    "rotation": None, "translation": None, "focal_px": None}) + "\n")
        done = len(read_jsonl(out_path))
    return read_jsonl(out_path)


def angle_deg(a, b):
    na, nb = math.sqrt(sum(x * x for x in a)), math.sqrt(sum(x * x for x in b))
    if na == 0 or nb == 0:
        return float("nan")
    c = sum(x * y for x, y in zip(a, b)) / (na * nb)
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def rot_err_deg(ra, rb):
    tr = sum(ra[i][k] * rb[i][k] for i in range(3) for k in range(3))  # trace(Ra Rbᵀ)
    return math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))


def metrics(scene, r):
    truth = {i for i, o in enumerate(scene["is_outlier"]) if not o}
    got = set(r["inliers"]) if r and r.get("ok") else set()
    tp = len(got & truth)
    ok = bool(r and r.get("ok") and r.get("rotation"))
    return {
        "ok": ok,
        "time_ms": r["time_ms"] if r else float("nan"),
        "recall": tp / len(truth) if truth else float("nan"),
        "precision": tp / len(got) if got else float("nan"),
        "rot_deg": rot_err_deg(r["rotation"], scene["rotation"]) if ok else float("nan"),
        "t_deg": angle_deg(r["translation"], scene["translation"]) if ok else float("nan"),
        "focal_rel": abs(r["focal_px"] / scene["focal_px"] - 1) if ok else float("nan"),
    }


def is_noise_row(scene):
    """The throughput issue's two-view rows: general motion, 1000 matches, 30 % outliers."""
    return scene["motion"] == "general" and scene["num_matches"] == 1000 and scene["outlier_ratio"] == 0.3


def noise_row_wins(scenes, results, other="opencv_magsac+focal"):
    """Per noise level: in how many scenes depthmine's rotation / focal error is below `other`'s."""
    lines = [f"| noise px | scenes | rot err smaller than {other} | focal err smaller | time smaller |", "|---|---|---|---|---|"]
    for noise in sorted({s["noise_px"] for s in scenes}):
        cell = [s for s in scenes if s["noise_px"] == noise]
        pairs = [(metrics(s, results["depthmine"].get(s["id"])), metrics(s, results[other].get(s["id"]))) for s in cell]
        wins = {k: sum(a[k] < b[k] for a, b in pairs) for k in ("rot_deg", "focal_rel", "time_ms")}
        lines.append(f"| {noise} | {len(cell)} | {wins['rot_deg']} | {wins['focal_rel']} | {wins['time_ms']} |")
    return "\n".join(lines)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        _, _, method, scenes_path, start, out_path, reps = sys.argv
        worker(method, scenes_path, int(start), out_path, int(reps))
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds-per-config", type=int, default=2)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--noise-rows", action="store_true",
                    help="only general motion / 1000 matches / 30 %% outliers, depthmine and OpenCV only")
    args = ap.parse_args()
    ensure_venv()
    OUT.mkdir(parents=True, exist_ok=True)
    bench = build() / "depthmine-bench"
    scenes_path = OUT / "two_view_scenes.jsonl"
    sh(bench, "make-scenes", scenes_path, args.seeds_per_config)
    scenes = read_jsonl(scenes_path)
    if args.noise_rows:
        scenes = [s for s in scenes if is_noise_row(s)]
        scenes_path = OUT / "two_view_scenes_noise_rows.jsonl"
        write_jsonl(scenes_path, scenes)

    results = {}
    sh(bench, "run-depthmine", scenes_path, OUT / "two_view_depthmine.jsonl", args.reps)
    results["depthmine"] = {r["id"]: r for r in read_jsonl(OUT / "two_view_depthmine.jsonl")}
    # Ablation: the fixed point's F without the graded final fit (depthmine ≤ 0.2).
    sh(bench, "run-depthmine", scenes_path, OUT / "two_view_depthmine_truncated.jsonl", args.reps, "truncated-fit")
    results["depthmine_truncated_fit"] = {r["id"]: r for r in read_jsonl(OUT / "two_view_depthmine_truncated.jsonl")}
    # Ablation: the paper's pipeline after F (focal search alone, no (f, R, t) refinement; depthmine ≤ 0.3).
    sh(bench, "run-depthmine", scenes_path, OUT / "two_view_depthmine_no_refine.jsonl", args.reps, "no-refine")
    results["depthmine_no_refine"] = {r["id"]: r for r in read_jsonl(OUT / "two_view_depthmine_no_refine.jsonl")}
    cv_rows, cv_times = run_opencv(scenes, args.reps)
    write_jsonl(OUT / "two_view_opencv_f.jsonl", cv_rows)
    # OpenCV's F through our focal search (the comparator the throughput issue names), and
    # through our focal search + refinement (so F's own quality shows with the same tail).
    for name, extra in (("opencv_magsac+focal", []), ("opencv_magsac+focal+refine", ["refine"])):
        path = OUT / f"two_view_{name.replace('+', '_')}.jsonl"
        sh(bench, "run-focal", scenes_path, OUT / "two_view_opencv_f.jsonl", path, args.reps, *extra)
        cv = {}
        for r in read_jsonl(path):
            r["time_ms"] = cv_times[r["id"]] + r["time_ms"]
            # Inlier quality is OpenCV's own, whatever the focal search made of it.
            r["inliers"] = next(c["inliers"] for c in cv_rows if c["id"] == r["id"])
            r["ok"] = r["ok"] and bool(r["inliers"])
            cv[r["id"]] = r
        results[name] = cv
    results["opencv_magsac_F_only"] = {
        c["id"]: {"id": c["id"], "ok": bool(c["inliers"]), "time_ms": cv_times[c["id"]], "inliers": c["inliers"],
                  "rotation": None, "translation": None, "focal_px": None}
        for c in cv_rows
    }
    if not args.noise_rows:
        results["poselib_shared_focal"] = {r["id"]: r for r in run_isolated("poselib", scenes_path, scenes, args.reps)}
        results["pycolmap_two_view"] = {r["id"]: r for r in run_isolated("pycolmap", scenes_path, scenes, args.reps)}

    table = {}
    for method, res in results.items():
        by_motion = {}
        for s in scenes:
            by_motion.setdefault(s["motion"], []).append(metrics(s, res.get(s["id"])))
            if is_noise_row(s):
                key = f"general, 1000 matches, 30% outliers, {s['noise_px']} px noise"
                by_motion.setdefault(key, []).append(metrics(s, res.get(s["id"])))
        table[method] = {
            motion: {
                "n": len(ms),
                "ok": sum(m["ok"] for m in ms),
                "median_time_ms": median([m["time_ms"] for m in ms]),
                "mean_recall": nanmean([m["recall"] for m in ms]),
                "mean_precision": nanmean([m["precision"] for m in ms]),
                "median_rot_deg": median([m["rot_deg"] for m in ms]),
                "median_t_deg": median([m["t_deg"] for m in ms]),
                "median_focal_rel_pct": 100 * median([m["focal_rel"] for m in ms]),
            }
            for motion, ms in by_motion.items()
        }
    name = "two_view_noise_rows" if args.noise_rows else "two_view"
    (OUT / f"{name}.json").write_text(json.dumps(table, indent=1))
    lines = [
        (f"{len(scenes)} scenes (general motion, 1000 matches, 30 % outliers, 0/0.5/1 px noise × "
         if args.noise_rows else
         f"{len(scenes)} scenes (motions × 200/1000/2000 matches × 0/30/50 % outliers × 0/0.5/1 px noise × ")
        + f"{args.seeds_per_config} seeds, FOV 30°–100°), {args.reps} repetitions, 1 thread.",
        "",
        "| method | motion | ok / n | median time ms | × depthmine time | inlier recall | inlier precision | rot err ° | t dir err ° | focal err % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for motion in list(table["depthmine"].keys()):
        base = table["depthmine"][motion]["median_time_ms"]
        for method in table:
            r = table[method][motion]
            lines.append(
                f"| {method} | {motion} | {r['ok']}/{r['n']} | {r['median_time_ms']:.2f} | {r['median_time_ms'] / base:.2f} | "
                f"{r['mean_recall']:.4f} | {r['mean_precision']:.4f} | {r['median_rot_deg']:.3f} | "
                f"{r['median_t_deg']:.3f} | {r['median_focal_rel_pct']:.2f} |"
            )
    if args.noise_rows:
        for other in ("opencv_magsac+focal", "opencv_magsac+focal+refine", "depthmine_no_refine"):
            lines += ["", noise_row_wins(scenes, results, other)]
    md = "\n".join(lines)
    (OUT / f"{name}.md").write_text(md + "\n")
    print(md)


if __name__ == "__main__":
    main()
