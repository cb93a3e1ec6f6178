#!/usr/bin/env python3
"""Real-data evaluation, to rerun after every change that touches quality: QANet on training
sets built from every real RGB-D set in ../shared/data (per set and pooled: AUC, upper bound,
random, gap share, every hand-made ranking), τ on real footage (each set judged by a
calibration fitted on the other sets: the default τ, the calibrated τ and the relative rule
"top 30 % of each sequence", precision = mean GT quality of what is kept, beside the set's mean =
a random choice), and every real video mined with the default τ, with --no-filter and with
--keep-top-fraction 0.3 --rank-per shot (images kept / written unfiltered, the score
distribution, the focal estimates, KITTI's against its calibrated focal length; the GT-free
cross-reconstruction agreement of what each rule keeps and drops).

No Python package is needed beyond the standard library (the binary does the work).

Usage: python3 bench/real/run.py [--out bench/out/real] [--pose-refinement] [--model M.json --threshold T]
--pose-refinement: build-set and mine refine (f, R, t) after the focal search (the two-view
default since 0.4.0; mining's default stays the search alone). --model/--threshold: another QANet
and its τ for eval, consistency, calibrate and mine (e.g. one trained on refined reconstructions).
"""
import argparse
import json
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import OUT, ROOT, build  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
# (name, folder, build-set flags); frames are few, so every pair of nearby frames is tried.
RGBD_SETS = [
    ("nyu_kinect_5", "rgbd/nyu_kinect_5",
     ["--format", "simple", "--intrinsics", "518,519,325.5,253.5", "--depth-scale", "0.001",
      "--pairs-per-sequence", "10", "--gap", "1:4"]),
    ("icl_nuim_5", "rgbd/icl_nuim_5",
     ["--format", "simple", "--intrinsics", "481.2,-480,319.5,239.5", "--depth-scale", "0.0002",
      "--pairs-per-sequence", "10", "--gap", "1:4"]),
    ("tum_fr1_desk_9", "rgbd/tum_fr1_desk_9",
     ["--format", "tum", "--intrinsics", "517.3,516.5,318.6,255.3", "--pairs-per-sequence", "30", "--gap", "1:8"]),
    ("sun3d_5", "rgbd/sun3d_5/seq-01",
     ["--format", "7scenes", "--pairs-per-sequence", "10", "--gap", "1:4"]),  # camera-intrinsics.txt: 570.34
    ("tum_pairs_2", ["rgbd/tum_pairs_2/case_1", "rgbd/tum_pairs_2/case_2"],
     ["--format", "pair", "--pairs-per-sequence", "1", "--gap", "1:1"]),  # kinect_params.txt: 525
    ("tum_fr2_pair", "rgbd/tum_fr2_pair",
     ["--format", "pair", "--intrinsics", "520.9,521.0,325.1,249.7", "--pairs-per-sequence", "1", "--gap", "1:1"]),
]
# Real RGB-D data here that no reader takes yet, and why.
NOT_READ = {}
VIDEOS = ["bikes.mp4", "kitti07.mp4", "solidWhiteRight.mp4", "cut3r_hotel.mp4", "cut3r_room_13", "apple.mp4",
          "tree.avi", "carphone_pristine.mp4"]
KITTI_FOCAL_PX, KITTI_WIDTH = 707.09, 1226


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)


# Set by main from the command line: flags for build-set and mine (two-view), and for every
# command that scores (model).
TWO_VIEW_FLAGS, MODEL_FLAGS, TAU_FLAGS = [], [], []


def qanet_sets(cli, out):
    rows, parts = [], []
    for name, folders, flags in RGBD_SETS:
        paths = [DATA / f for f in ([folders] if isinstance(folders, str) else folders)]
        if not all(p.exists() for p in paths):
            rows.append({"set": name, "skipped": "not in ../shared/data"})
            continue
        jsonl = out / f"{name}.jsonl"
        r = run([cli, "-q", "qanet", "build-set", "--rgbd", *paths, *flags, *TWO_VIEW_FLAGS, "--out", jsonl])
        if r.returncode != 0 or not jsonl.exists() or not jsonl.read_text().strip():
            rows.append({"set": name, "skipped": (r.stderr.strip().splitlines() or ["no reconstruction"])[-1]})
            continue
        parts.append(jsonl.read_text())
        rows.append({"set": name, **evaluate(cli, jsonl)})
    pooled = out / "pooled.jsonl"
    pooled.write_text("".join(p if p.endswith("\n") else p + "\n" for p in parts))
    if parts:
        rows.append({"set": "pooled", **evaluate(cli, pooled)})
    return rows


TOP_FRACTION = 0.3


def calibrations(cli, out, sets):
    """Each real set as the test set of a calibration fitted on the pooled other real sets."""
    names = [r["set"] for r in sets if "skipped" not in r and r["set"] != "pooled"]
    rows = []
    for test in names:
        train = out / f"calib_train_without_{test}.jsonl"
        train.write_text("".join((out / f"{n}.jsonl").read_text() for n in names if n != test))
        if not train.read_text().strip():
            continue
        r = run([cli, "qanet", "calibrate", "--train", train, "--test", out / f"{test}.jsonl",
                 "--top-fraction", TOP_FRACTION, "--json", *MODEL_FLAGS])
        if r.returncode != 0:
            rows.append({"set": test, "skipped": (r.stderr.strip().splitlines() or ["failed"])[-1]})
            continue
        rows.append({"set": test, **json.loads(r.stdout)})
    return rows


def evaluate(cli, jsonl):
    """QANet's eval, plus the cross-reconstruction consistency (no GT) and how it ranks."""
    row = json.loads(run([cli, "qanet", "eval", "--data", jsonl, "--json", "--bootstrap", "1000", *MODEL_FLAGS]).stdout)
    row["consistency"] = json.loads(run([cli, "qanet", "consistency", "--data", jsonl, "--json", *MODEL_FLAGS]).stdout)
    return row


def manifests(folder):
    return [json.loads(p.read_text()) for p in sorted((folder / "manifests").glob("*.json"))]


def mine_videos(cli, out):
    rows = []
    for video in VIDEOS:
        path = DATA / "video" / video
        if not path.exists():
            rows.append({"video": video, "skipped": "not in ../shared/data"})
            continue
        stem = video.split(".")[0]
        folders = {"filtered": out / f"mine_{stem}", "unfiltered": out / f"mine_{stem}_uf",
                   "top": out / f"mine_{stem}_top", "fused": out / f"mine_{stem}_fused"}
        flags_of = {"filtered": [], "unfiltered": ["--no-filter"],
                    "top": ["--keep-top-fraction", TOP_FRACTION, "--rank-per", "shot"],
                    "fused": ["--keep-top-fraction", TOP_FRACTION, "--rank-per", "shot", "--rank-by", "fused"]}
        for kind, folder in folders.items():
            shutil.rmtree(folder, ignore_errors=True)
            flags = flags_of[kind]
            tau = TAU_FLAGS if kind == "filtered" else []
            r = run([cli, "-q", "mine", path, "--out", folder, "--no-progress", *flags, *TWO_VIEW_FLAGS,
                     *MODEL_FLAGS, *tau])
            if r.returncode not in (0, 3):
                sys.exit(f"mine {video}: {r.stderr}")
        f, u = manifests(folders["filtered"])[0], manifests(folders["unfiltered"])[0]
        top, fused = manifests(folders["top"])[0], manifests(folders["fused"])[0]
        scores = f["stats"]["scores"]
        focals = [r["focal_px"] for r in u["images"]]
        width = f["stats"]["width"]
        row = {
            "video": video,
            "status": f["status"],
            "frames": f["stats"]["frames_decoded"],
            "size": f"{width}×{f['stats']['height']}",
            "pairs_planned": f["stats"]["pairs_planned"],
            "reconstructed": f["stats"]["reconstructions"],
            "images_kept": f["stats"]["images"],
            "images_unfiltered": u["stats"]["images"],
            "images_top": top["stats"]["images"],
            "images_fused": fused["stats"]["images"],
            "rejections": f["stats"]["rejections"],
            "score_quartiles": statistics.quantiles(scores, n=4) if len(scores) >= 2 else scores,
            "focal_px_median": statistics.median(focals) if focals else None,
        }
        # Cross-reconstruction agreement (no GT) of the reconstructions with a partner, split at τ.
        tau = json.loads((folders["filtered"] / "run.json").read_text())["threshold"]  # the default τ
        pairs = [(sc, a) for sc, a in zip(scores, f["stats"].get("agreement", [])) if a is not None]
        mean = lambda v: statistics.fmean(v) if v else None  # noqa: E731
        row["agreement"] = {"with_partner": len(pairs), "all": mean([a for _, a in pairs]),
                            "kept": mean([a for sc, a in pairs if sc >= tau]),
                            "rejected": mean([a for sc, a in pairs if sc < tau])}
        cut = top["stats"].get("relative_cutoffs", [])
        rel = [(sc >= c, a) for sc, c, a in zip(top["stats"]["scores"], cut, top["stats"].get("agreement", []))
               if a is not None]
        row["agreement_top"] = {"kept": mean([a for k, a in rel if k]), "rejected": mean([a for k, a in rel if not k])}
        fs = fused["stats"]
        rel = [(k >= c, a) for k, c, a in zip(fs.get("relative_keys", []), fs.get("relative_cutoffs", []),
                                               fs.get("agreement", [])) if a is not None]
        row["agreement_fused"] = {"kept": mean([a for k, a in rel if k]), "rejected": mean([a for k, a in rel if not k])}
        if stem == "kitti07" and focals:
            truth = KITTI_FOCAL_PX * width / KITTI_WIDTH
            row["focal_truth_px"] = truth
            row["focal_error_median_pct"] = 100 * statistics.median(abs(x / truth - 1) for x in focals)
        rows.append(row)
    return rows


def num(v, digits=3):
    """A number for a table; null (NaN in the JSON) as a dash."""
    return "—" if v is None else f"{v:.{digits}f}"


def markdown(sets, calib, videos):
    md = ["### QANet on real RGB-D sets (the shipped model)", "",
          "95 %: the gap share's percentile interval over 1000 resamples of the set's reconstructions (with "
          "replacement); above every hand-made: the share of those resamples in which QANet's gap share beats "
          "every hand-made ranking's (`qanet eval --bootstrap`).", "",
          "| set | reconstructions | AUC | upper | random | gap share | 95 % (resampled) | above every hand-made | reproj. error | inlier count | tri. angle | focal obs. |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sets:
        if "skipped" in r:
            md.append(f"| {r['set']} | skipped: {r['skipped']} | | | | | | | | | | |")
            continue
        b = r["baselines"]
        boot = r.get("bootstrap", {}).get("qanet")

        def f(v, digits=2):
            # One record has no ranking: eval reports null.
            return "—" if v is None else f"{v:.{digits}f}"

        md.append(f"| {r['set']} | {r['records']} | {f(r['auc'])} | {f(r['auc_upper'])} | {f(r['auc_random'])} | "
                  f"{f(r['gap_share'], 3)} | "
                  + (f"{boot['low']:.2f}–{boot['high']:.2f} | {100 * boot['best_share']:.0f} % | " if boot else "— | — | ")
                  + f"{f(b['reprojection_error'])} | {f(b['inlier_count'])} | "
                  f"{f(b['median_triangulation_angle'])} | {f(b['focal_observability'])} |")
    for name, why in NOT_READ.items():
        md.append(f"| {name} | not read: {why} | | | | | | | | | | |")
    md += ["", "### Cross-reconstruction consistency (no GT) on the same sets", "",
           "Reconstructions that share a frame with another; Spearman with GT quality, and the AUC gap share "
           "of each ranking on that subset.", "",
           "| set | with a partner | mean agreement | Spearman consistency | Spearman QANet | gap: consistency | gap: QANet | gap: QANet+consistency |",
           "|---|---|---|---|---|---|---|---|"]
    for r in sets:
        c = r.get("consistency")
        if not c:
            continue
        if "rankings" not in c:
            md.append(f"| {r['set']} | {c['with_partner']} of {c['records']} | — | | | | | |")
            continue
        k = c["rankings"]
        md.append(f"| {r['set']} | {c['judged']} of {c['records']} | {num(c['mean_agreement'])} | "
                  f"{num(c['spearman_consistency_gt'])} | {num(c['spearman_qanet_gt'])} | "
                  f"{num(k['consistency']['gap_share'])} | {num(k['qanet']['gap_share'])} | "
                  f"{num(k['qanet+consistency']['gap_share'])} |")
    md += ["", "### τ on real footage: each set judged by a calibration fitted on the other real sets", "",
           f"Precision = mean GT quality of what is kept; the set's mean quality is what a random choice keeps. "
           f"Relative rule: the top {100 * TOP_FRACTION:.0f} % of each sequence's scores.", "",
           "| test set | records | mean quality (random) | default τ: precision | yield | calibrated τ (0.9) | precision | yield | "
           f"top {100 * TOP_FRACTION:.0f} %: precision | yield | top {100 * TOP_FRACTION:.0f} % fused: precision | yield | "
           "MAE calibrated | MAE constant |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ordered = ["", "The same rules counted on the pairs the miner could write from what they keep (GT agreement of "
               "`gt_quality.ordered_pairs`, the mining GT test's measure), beside an oracle that keeps each "
               "sequence's top records by that figure itself:", "",
               f"| test set | all | default τ | top {100 * TOP_FRACTION:.0f} % | top {100 * TOP_FRACTION:.0f} % fused | "
               f"oracle top {100 * TOP_FRACTION:.0f} % |", "|---|---|---|---|---|---|"]
    for r in calib:
        if "skipped" in r:
            md.append(f"| {r['set']} | skipped: {r['skipped']} | | | | | | | | | | | | |")
            continue
        o = r.get("ordered_pairs", {})
        ordered.append(f"| {r['set']} | {num(o.get('test_mean'))} | {num(o.get('default_tau'))} | "
                       f"{num(o.get('top_fraction'))} | {num(o.get('top_fraction_fused'))} | "
                       f"{num(o.get('oracle_top_fraction'))} |")
        pct = lambda v: "—" if v is None else f"{100 * v:.0f} %"  # noqa: E731
        md.append(f"| {r['set']} | {r['test']} | {num(r['test_mean_quality'])} | {num(r['default_test_precision'])} | "
                  f"{pct(r['default_test_yield'])} | {num(r['tau'], 2)} | {num(r['test_precision'])} | "
                  f"{pct(r['test_yield'])} | {num(r['top_fraction_test_precision'])} | "
                  f"{pct(r['top_fraction_test_yield'])} | {num(r['top_fraction_fused_test_precision'])} | "
                  f"{pct(r['top_fraction_fused_test_yield'])} | {num(r['mae_calibrated'])} | {num(r['mae_constant'])} |")
    md += ordered
    md += ["", f"### Real videos mined (default τ, --no-filter, --keep-top-fraction {TOP_FRACTION} --rank-per shot [--rank-by fused])", "",
           "| video | size | frames | pairs | reconstructed | images kept | unfiltered | kept share | top-fraction images | fused top-fraction images | score quartiles | focal px (median) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in videos:
        if "skipped" in r:
            md.append(f"| {r['video']} | skipped: {r['skipped']} | | | | | | | | | | |")
            continue
        share = r["images_kept"] / r["images_unfiltered"] if r["images_unfiltered"] else float("nan")
        q = ", ".join(f"{x:.2f}" for x in r["score_quartiles"])
        focal = f"{r['focal_px_median']:.0f}" if r["focal_px_median"] else "—"
        if "focal_truth_px" in r:
            focal += f" (truth {r['focal_truth_px']:.0f}; median error {r['focal_error_median_pct']:.0f} %)"
        md.append(f"| {r['video']} | {r['size']} | {r['frames']} | {r['pairs_planned']} | {r['reconstructed']} | "
                  f"{r['images_kept']} | {r['images_unfiltered']} | {share:.2f} | {r['images_top']} | {r['images_fused']} | "
                  f"{q} | {focal} |")
    md += ["", "Cross-reconstruction agreement (no GT) of the reconstructions that share a frame, split by each rule:", "",
           "| video | with a partner | all | score ≥ τ | score < τ | top fraction | not top | fused top | not fused top |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in videos:
        if "agreement" in r:
            a, t, fu = r["agreement"], r["agreement_top"], r["agreement_fused"]
            md.append(f"| {r['video']} | {a['with_partner']} of {r['reconstructed']} | {num(a['all'])} | "
                      f"{num(a['kept'])} | {num(a['rejected'])} | {num(t['kept'])} | {num(t['rejected'])} | "
                      f"{num(fu['kept'])} | {num(fu['rejected'])} |")
    return "\n".join(md)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=OUT / "real")
    ap.add_argument("--pose-refinement", action="store_true", help="build-set and mine refine (f, R, t)")
    ap.add_argument("--model", type=Path, help="another QANet model (default: the shipped one)")
    ap.add_argument("--threshold", type=float, help="τ for mining with --model")
    args = ap.parse_args()
    if args.pose_refinement:
        TWO_VIEW_FLAGS.append("--pose-refinement")
    if args.model:
        if args.threshold is None:
            sys.exit("--model needs --threshold (its τ for mining)")
        MODEL_FLAGS.extend(["--model", args.model.resolve()])
        TAU_FLAGS.extend(["--threshold", args.threshold])
    if not DATA.exists():
        sys.exit(f"{DATA} not found: the real data is needed")
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    sets = qanet_sets(cli, args.out)
    calib = calibrations(cli, args.out, sets)
    videos = mine_videos(cli, args.out)
    md = markdown(sets, calib, videos)
    (args.out / "real.md").write_text(md + "\n")
    (args.out / "real.json").write_text(json.dumps({"qanet": sets, "calibration": calib, "videos": videos}, indent=1))
    print(md)


if __name__ == "__main__":
    main()
