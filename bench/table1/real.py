#!/usr/bin/env python3
"""Table 1 on real footage (the real-data issue, item 5): does QANet filtering train a better depth
network when the training videos are real?

1. Mines every real video in ../shared/data/video (driving, a street, a hotel walk, a room, an
   object arc, handheld and in-car clips) six ways: YT (the default τ), YT-top30 (the relative
   rule `--keep-top-fraction 0.3 --rank-per shot`, no τ), YT-top30-fused (the same ranked by
   score and agreement, `--rank-by fused`), YT_UF (`--no-filter`), YT_UF-random (random subsets
   of YT_UF with YT-top30's image count, or --random-like SET's, one per training seed) and YT_Col
   (the pairs planned in YT_UF reconstructed by pycolmap, then `mine --reconstructions
   --no-filter`).
2. Tests on every real RGB-D frame here (NYU, ICL-NUIM, TUM fr1/desk, TUM fr2, the TUM pairs,
   SUN3D): 300 point pairs per frame drawn from GT depth (ratio ≥ 1.02). None of these frames,
   and none of their scenes, is in a training video.
3. Trains the same small hourglass on each set for the same wall-clock budget, once per training
   seed, and prints WHDR (mean and range over seeds) with the trivial rules ("the lower point is
   closer", a coin flip) as rows. Real videos have no GT depth, so there is no label-agreement
   column. Nothing else should run meanwhile: the budget is wall-clock time.

With --ablate-row-channel every model is also trained without the network's row-coordinate input
(`depth train --no-row-channel`, the published hourglass), interleaved with the default one so both
meet the same machine, and the table gets a column for it.

With --row-prior every model is also trained with its output starting as the rule "the lower
point is closer" (`depth train --row-prior`: a learned gain on the row, the head at zero),
interleaved with the default one, and the table gets a column for it.

With --pretrain M a network is first trained for M minutes per seed on renders (the synthetic
Table 1's training clips, seeds 7000…, mined with the default τ: our own pipeline's labels, no real
data) and every model is also trained from that network's weights (`depth train --init`),
interleaved with the one from scratch; the table gets a column for it and a row for the pretrained
network alone, so what the real videos add to it is measured on the same test frames.

With --mine-flags=FLAGS every mining run gets FLAGS too (e.g. --mine-flags=--pose-refinement; the "="
keeps argparse from reading a flag as an option), and --tag T
writes to bench/out/table1_real_T.* so that two variants can be run back to back.

Usage: python3 bench/table1/real.py [--minutes 3] [--seeds 0,1] [--ablate-row-channel] [--row-prior] [--sets YT,YT_UF]
       [--pretrain 6 [--pretrain-clips 40]] [--random-like YT] [--mine-flags FLAGS] [--tag T]
Results: bench/out/table1_real[_T].{md,json}.
"""
import argparse
import importlib.util
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build, ensure_venv  # noqa: E402

# The synthetic Table 1's helpers (test-set writer, random subsets, mining), loaded under a name
# of their own.
_spec = importlib.util.spec_from_file_location("table1_synthetic", Path(__file__).resolve().parent / "run.py")
synthetic = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(synthetic)

VIDEOS = ["bikes.mp4", "kitti07.mp4", "solidWhiteRight.mp4", "cut3r_hotel.mp4", "cut3r_room_13", "apple.mp4",
          "tree.avi", "carphone_pristine.mp4"]
TOP = ["--keep-top-fraction", "0.3", "--rank-per", "shot"]
SETS = ["YT", "YT-top30", "YT-top30-fused", "YT_UF", "YT_UF-random", "YT_Col"]


def nearest(stamp, files):
    return min(files, key=lambda f: abs(float(f.stem) - stamp))


def real_test_frames(data):
    """(rgb path, depth array; 0 = invalid, any unit) for every real RGB-D frame here."""
    import cv2

    def depth(path):
        d = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        return None if d is None else d.astype("float64")

    frames = synthetic.real_test_frames(data)  # NYU, ICL-NUIM, TUM fr2 pair
    tum = data / "rgbd" / "tum_fr1_desk_9"
    depths = sorted((tum / "depth").glob("*.png"))
    for rgb in sorted((tum / "rgb").glob("*.png")):
        if depths:
            frames.append((rgb, depth(nearest(float(rgb.stem), depths))))
    for case in sorted((data / "rgbd" / "tum_pairs_2").glob("case_*")):
        for k in ("prev", "curr"):
            frames.append((case / f"img_{k}.png", depth(case / f"dep_{k}.png")))
    for rgb in sorted((data / "rgbd" / "sun3d_5" / "seq-01").glob("frame-*.color.png")):
        frames.append((rgb, depth(rgb.with_name(rgb.name.replace(".color.", ".depth.")))))
    return [(r, d) for r, d in frames if d is not None and r.exists()]


def table(rows, test_name, rules, args, seconds, pretrained=None):
    extra = ([("whdr_no_row", " without the row channel |")] if args.ablate_row_channel else []) + (
        [("whdr_prior", " starting as the rule (`--row-prior`) |")] if args.row_prior else []) + (
        [("whdr_pre", " fine-tuned from the renders' network |")] if args.pretrain else [])
    md = [f"| Training set (real videos) | images | WHDR {test_name} |" + "".join(c[1] for c in extra),
          "|---|---|---|" + "---|" * len(extra)]
    for r in rows:
        md.append(f"| {r['training_set']} | {r['images']} | {synthetic.cell(r['whdr'])} |"
                  + "".join(f" {synthetic.cell(r[key])} |" for key, _ in extra))
    if pretrained:
        md.append(f"| renders only ({pretrained['images']} mined synthetic images, {args.pretrain} min; no real video) "
                  f"| 0 | {synthetic.cell(pretrained['whdr'])} |" + " — |" * len(extra))
    for rule, v in rules.items():
        md.append(f"| rule: {rule.replace('_', ' ')} | — | {v:.2f} % |" + " — |" * len(extra))
    md += ["", f"Mean (min–max) over training seeds {args.seeds}; {args.minutes} min of training per model on this "
               f"machine; run of {seconds:.0f} s."
           + (f" Every mining run with `{args.mine_flags}`." if args.mine_flags else "")]
    return "\n".join(md)


def pretrain(binary, args, seeds, test_index, out):
    """Renders the synthetic Table 1's training clips (shared with bench/table1/run.py), mines
    them with the default τ and trains one network per seed on them for --pretrain minutes.
    Returns the row of those networks alone on the test frames and {seed: model file in out}."""
    work = OUT / "table1"
    seqs = [work / "clips" / f"train{7000 + i}" for i in range(args.pretrain_clips)]
    for i, seq in enumerate(seqs):
        synthetic.synth(binary, seq, 7000 + i, synthetic.SCENARIOS[i % len(synthetic.SCENARIOS)], 60)
    index = synthetic.mine(binary, seqs, work / "YT_pretrain", 0)
    row, models = {"images": synthetic.count_lines(index), "whdr": [], "runs": []}, {}
    for seed in seeds:
        models[seed] = out / f"model_pretrain_seed{seed}.dmd"
        subprocess.check_call([str(binary), "depth", "train", "--train", str(index), "--out", str(models[seed]),
                               "--minutes", str(args.pretrain), "--seed", str(seed), "--no-progress"])
        r = json.loads(subprocess.check_output([str(binary), "depth", "eval", "--model", str(models[seed]), "--test",
                                                str(test_index), "--json"]))
        row["whdr"].append(r["whdr"])
        row["runs"].append({"seed": seed, **r})
        print(json.dumps({"pretrained": seed, "images": row["images"], "whdr": r["whdr"]}), flush=True)
    return row, models


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--ablate-row-channel", action="store_true",
                    help="also train every model without the row-coordinate input, interleaved")
    ap.add_argument("--row-prior", action="store_true",
                    help="also train every model starting as the lower-is-closer rule, interleaved")
    ap.add_argument("--pretrain", type=float, default=0.0,
                    help="minutes of training on mined renders first; every model is also fine-tuned from it")
    ap.add_argument("--pretrain-clips", type=int, default=40, help="rendered training clips for --pretrain")
    ap.add_argument("--random-like", default="YT-top30", choices=[s for s in SETS if s != "YT_UF-random"],
                    help="YT_UF-random takes this set's image count (YT: the paper's size-matched comparison)")
    ap.add_argument("--sets", default=",".join(SETS), help="training sets to train and test (all are mined)")
    ap.add_argument("--mine-flags", default="", help="more flags for every mining run, e.g. --pose-refinement")
    ap.add_argument("--tag", default="", help="suffix of the output names")
    args = ap.parse_args()
    extra = shlex.split(args.mine_flags)
    suffix = f"_{args.tag}" if args.tag else ""
    names = args.sets.split(",")
    unknown = sorted(set(names) - set(SETS))
    if unknown:
        sys.exit(f"unknown training sets {unknown}; known: {SETS}")
    seeds = [int(x) for x in args.seeds.split(",")]
    ensure_venv()
    from colmap_pairs import reconstruct_planned_pairs

    data = Path(os.environ.get("DEPTHMINE_SHARED_DATA", ROOT.parent / "shared" / "data"))
    videos = [data / "video" / v for v in VIDEOS if (data / "video" / v).exists()]
    if not videos:
        sys.exit(f"no real video in {data / 'video'}")
    binary = build() / "depthmine"
    work = OUT / f"table1_real{suffix}"
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    sets = {"YT": synthetic.mine(binary, videos, work / "YT", 0, *extra),
            "YT-top30": synthetic.mine(binary, videos, work / "YT-top30", 0, *TOP, *extra),
            "YT-top30-fused": synthetic.mine(binary, videos, work / "YT-top30-fused", 0, *TOP, "--rank-by", "fused",
                                             *extra),
            "YT_UF": synthetic.mine(binary, videos, work / "YT_UF", 0, "--no-filter", *extra)}
    col_records = work / "YT_Col_records.jsonl"
    col_counts = reconstruct_planned_pairs(work / "YT_UF", col_records)
    sets["YT_Col"] = synthetic.mine(binary, videos, work / "YT_Col", 0, "--no-filter", "--reconstructions", col_records,
                                    *extra)
    counts = {k: synthetic.count_lines(v) for k, v in sets.items()}
    counts["YT_UF-random"] = min(counts[args.random_like], counts["YT_UF"])
    print(f"mined ({time.time() - t0:.0f} s): {counts}; pycolmap: {col_counts}", flush=True)
    test_name = "real RGB-D (NYU, ICL, TUM fr1/fr2/pairs, SUN3D)"
    frames = real_test_frames(data)
    test_dir = work / "test_real"
    import shutil

    shutil.rmtree(test_dir, ignore_errors=True)
    test_index, test_frames = synthetic.make_test_set("real", frames, test_dir, 2)
    print(f"test set: {test_frames} frames, up to 300 GT pairs each", flush=True)
    rows, rules = [], {}
    variants = synthetic.training_variants(args.ablate_row_channel, args.row_prior)
    pretrained, init = None, {}
    if args.pretrain:
        variants.append(("_pre", None))  # flags per seed: --init that seed's pretrained model
        pretrained, init = pretrain(binary, args, seeds, test_index, work)
    for name in names:
        if counts[name] == 0:
            rows.append({"training_set": name, "images": 0, "runs": [],
                         **{f"whdr{tag}": [float("nan")] for tag, _ in variants}})
            continue
        row = {"training_set": name, "images": counts[name], "runs": [], **{f"whdr{tag}": [] for tag, _ in variants}}
        for seed in seeds:
            index = (synthetic.random_subset(work / "YT_UF", counts["YT_UF-random"], seed) if name == "YT_UF-random"
                     else sets[name])
            for tag, flags in variants:
                model = work / f"model_{name}_seed{seed}{tag}.dmd"
                flags = ["--init", str(init[seed])] if flags is None else flags
                subprocess.check_call([str(binary), "depth", "train", "--train", str(index), "--out", str(model),
                                       "--minutes", str(args.minutes), "--seed", str(seed), "--no-progress", *flags])
                r = json.loads(subprocess.check_output([str(binary), "depth", "eval", "--model", str(model), "--test",
                                                        str(test_index), "--json"]))
                row[f"whdr{tag}"].append(r["whdr"])
                row["runs"].append({"seed": seed, "variant": tag or "default", **r})
                rules = r.get("rules", rules)
                print(json.dumps({"training_set": name, "seed": seed, "variant": tag or "default", "whdr": r["whdr"]}),
                      flush=True)
        rows.append(row)
    seconds = time.time() - t0
    text = table(rows, test_name, rules, args, seconds, pretrained)
    print(text)
    (OUT / f"table1_real{suffix}.md").write_text(text + "\n")
    (OUT / f"table1_real{suffix}.json").write_text(json.dumps(
        {"args": vars(args), "seconds": seconds, "counts": counts, "pycolmap": col_counts,
         "test": {"frames": test_frames}, "rows": rows, "pretrained": pretrained, "rules": rules}, indent=1))


if __name__ == "__main__":
    main()
