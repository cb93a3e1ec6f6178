#!/usr/bin/env python3
"""The paper's Table 1 in miniature: does QANet filtering train a better depth network?

1. Renders training clips with `depthmine synth` (seeds 7000…, every scenario) and mines them
   twice: YT (QANet-filtered, the default) and YT_UF (`--no-filter`: every reconstruction, a
   frame takes the one with most points). YT_UF-random is a random subset of YT_UF with YT's
   image count (one subset per training seed). YT_Col: the pairs planned in YT_UF reconstructed
   by off-the-shelf COLMAP through pycolmap (colmap_pairs.py: its SIFT, matching, two-view
   geometry, triangulation and bundle adjustment), then `depthmine mine --reconstructions
   --no-filter`, so its point pairs are sampled exactly as YT_UF's.
2. Held-out test data with GT pairs: other synthetic clips (seeds 9000…) and the real RGB-D
   frames in ../shared/data/rgbd, 300 pairs per frame sampled from GT depth (ratio ≥ 1.02),
   written in the YouTube3D layout.
3. Trains the same small hourglass on each training set for the same time budget, once per
   training seed, and prints WHDR on each test set (mean and range over the seeds) in the
   paper's layout. Results go to bench/out/table1.{md,json}. Nothing else should run on the
   machine meanwhile: the budget is wall-clock time.

Usage: python3 bench/table1/run.py [--clips 40] [--test-clips 8] [--frames 60] [--minutes 5] [--seeds 0,1]
       python3 bench/table1/run.py --seeds 2 --append   # more seeds into the last table (same options)
       python3 bench/table1/run.py --retable            # the table again from bench/out/table1.json
       python3 bench/table1/run.py --sets YT,YT_UF-random --seeds 0 --ablate-row-channel
           # each model also trained without the row-coordinate input (`depth train --no-row-channel`,
           # the published hourglass), interleaved; results in bench/out/table1-row-ablation.{md,json}
       python3 bench/table1/run.py --sets YT,YT_UF-random --seeds 0,1 --row-prior
           # each model also trained starting as "the lower point is closer" (`depth train --row-prior`),
           # interleaved; results in bench/out/table1-row-prior.{md,json}
"""
import argparse
import csv
import json
import os
import random
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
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


def random_subset(uf_dir, count, seed):
    rows = [l for l in (uf_dir / "index.csv").read_text().splitlines() if l.strip()]
    rng = random.Random(seed)
    pick = sorted(rng.sample(rows, min(count, len(rows))))
    path = uf_dir / f"index_random_seed{seed}.csv"
    path.write_text("\n".join(pick) + "\n")
    return path


def training_gt_agreement(index):
    """% of a training set's pairs whose relation agrees with the synthetic GT depth of its frame
    (pairs on equal or missing GT depth are not counted): how clean each set's labels are."""
    import cv2
    import numpy as np

    root = Path(index).parent
    records = {}
    for line in (root / "records.jsonl").read_text().splitlines():
        r = json.loads(line)
        records[r["annotation_path"]] = r
    agree = total = 0
    for line in Path(index).read_text().splitlines():
        if not line.strip():
            continue
        r = records[line.split(",")[1]]
        seq = Path(r["video"])
        depth = cv2.imread(str(sorted((seq / "depth").glob("*.png"))[r["frame"]]), cv2.IMREAD_UNCHANGED).astype("float64")
        a = np.load(root / r["annotation_path"])
        h, w = depth.shape
        za = depth[(a[0] * h).astype(int).clip(0, h - 1), (a[1] * w).astype(int).clip(0, w - 1)]
        zb = depth[(a[2] * h).astype(int).clip(0, h - 1), (a[3] * w).astype(int).clip(0, w - 1)]
        ok = (za > 0) & (zb > 0) & (za != zb)
        agree += int(((za > zb) == (a[4] > 0))[ok].sum())
        total += int(ok.sum())
    return 100.0 * agree / max(total, 1), total


def count_lines(path):
    return sum(1 for l in Path(path).read_text().splitlines() if l.strip())


def mine(binary, inputs, out, seed, *extra):
    shutil.rmtree(out, ignore_errors=True)
    subprocess.check_call([str(binary), "-q", "mine", *map(str, inputs), "--out", str(out), "--no-progress",
                           "--seed", str(seed), *map(str, extra)], stdout=subprocess.DEVNULL)
    return out / "index.csv"


# The paper's Table 1 (WHDR on DIW, %), for the layout.
SETS = ["YT", "YT_UF", "YT_UF-random", "YT_Col"]
PAPER = {"YT": ("YouTube3D", 19.01), "YT_UF": ("YT_UF", 25.11), "YT_Col": ("YT_Col", 34.47), "YT_UF-random": (None, None)}


def cell(v):
    """WHDR values of one row and test set: mean (min–max) over the seeds, or the one value."""
    return f"{statistics.mean(v):.2f} % ({min(v):.2f}–{max(v):.2f})" if len(v) > 1 else f"{v[0]:.2f} %"


def training_variants(ablate_row_channel, row_prior=False):
    """(tag of the model file and of its row's `whdr{tag}` key, extra `depth train` flags) per model
    trained for one set and seed: the default network, without the row channel and with the row
    prior (`depth train --row-prior`) if asked."""
    return ([("", [])] + ([("_no_row", ["--no-row-channel"])] if ablate_row_channel else [])
            + ([("_prior", ["--row-prior"])] if row_prior else []))


def table(rows, names, args, sessions):
    ablate = getattr(args, "ablate_row_channel", False)
    columns = [(n, "whdr", f"WHDR {n}") for n in names]
    if ablate:
        columns += [(n, "whdr_no_row", f"WHDR {n} without the row channel") for n in names]
    if getattr(args, "row_prior", False):
        columns += [(n, "whdr_prior", f"WHDR {n} starting as the rule") for n in names]
    md = ["| Training set | paper: WHDR on DIW | images | pairs agreeing with GT | "
          + " | ".join(c[2] for c in columns) + " |",
          "|---|---|---|---|" + "---|" * len(columns)]
    for r in rows:
        label, paper = PAPER[r["training_set"]]
        cells = []
        for n, key, _ in columns:
            cells.append(cell(r[key][n]))
        agreement = r.get("gt_agreement")
        agreement = f"{agreement[0]:.2f} % of {agreement[1]}" if agreement else "—"
        md.append(f"| {r['training_set']} | {f'{paper:.2f} % ({label})' if paper else '—'} | {r['images']} | "
                  f"{agreement} | " + " | ".join(cells) + " |")
    # The trivial rules on the same test pairs (`depth eval` reports them beside every model).
    first = next((run for r in rows for run in r["runs"] if all("rules" in run.get(n, {}) for n in names)), None)
    if first:
        for rule in first[names[0]]["rules"]:
            cells = [f"{first[n]['rules'][rule]:.2f} %" for n in names] + ["—"] * (len(columns) - len(names))
            md.append(f"| rule: {rule.replace('_', ' ')} | — | — | — | " + " | ".join(cells) + " |")
    md.append("")
    done = "; ".join(f"seeds {r['seeds']} in a run of {r['seconds']:.0f} s" for r in sessions)
    md.append(f"Mean (min–max) over training seeds {args.seeds}; {args.clips} training clips, {args.test_clips} "
              f"test clips, {args.frames} frames each; {args.minutes} min of training per model on this machine; "
              f"{done}.")
    return "\n".join(md)


def sessions_of(saved):
    """The runs a saved table was made in (older files kept one duration)."""
    if "sessions" in saved:
        return saved["sessions"]
    return [{"seeds": saved["args"]["seeds"], "seconds": saved.get("seconds") or sum(saved["timings"].values())}]


def appended(saved, new):
    """`new`'s seeds added to `saved`'s rows: the same clips, options and mined sets, or an error."""
    keys = ["clips", "test_clips", "frames", "minutes", "mine_seed"]
    if any(saved["args"][k] != new["args"][k] for k in keys):
        sys.exit(f"--append: the saved table used other options ({ {k: saved['args'][k] for k in keys} })")
    old_seeds = saved["args"]["seeds"].split(",")
    saved["sessions"] = sessions_of(saved) + new["sessions"]
    for old, row in zip(saved["rows"], new["rows"]):
        if (old["training_set"], old["images"]) != (row["training_set"], row["images"]):
            sys.exit(f"--append: {row['training_set']} mined into {row['images']} images, the saved table has {old['images']}")
        for run in row["runs"]:
            if str(run["seed"]) in old_seeds:
                continue
            old["runs"].append(run)
            for n in old["whdr"]:
                old["whdr"][n].append(run[n]["whdr"])
    seeds = old_seeds + [s for s in new["args"]["seeds"].split(",") if s not in old_seeds]
    saved["args"]["seeds"] = ",".join(seeds)
    saved.pop("seconds", None)
    return saved


def add_agreement(rows, work, seeds):
    for r in rows:
        name = r["training_set"]
        # The first seed's subset, drawn again (the same rows for the same seed and set).
        index = (random_subset(work / "YT_UF", r["images"], int(seeds[0])) if name == "YT_UF-random"
                 else work / name / "index.csv")
        r["gt_agreement"] = training_gt_agreement(index)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", type=int, default=40)
    ap.add_argument("--test-clips", type=int, default=8)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--seeds", default="0,1", help="training seeds (and YT_UF-random subsets)")
    ap.add_argument("--mine-seed", type=int, default=0)
    ap.add_argument("--retable", action="store_true", help="only recompute the GT agreement and the table of the last run")
    ap.add_argument("--append", action="store_true",
                    help="add these seeds' models to the last run's table (same clips and options; mining is redone and must give the same sets)")
    ap.add_argument("--sets", default=",".join(SETS), help="training sets to train and test (YT and YT_UF are always mined)")
    ap.add_argument("--ablate-row-channel", action="store_true",
                    help="also train every model without the row-coordinate input, interleaved "
                         "(results in bench/out/table1-row-ablation.{md,json})")
    ap.add_argument("--row-prior", action="store_true",
                    help="also train every model starting as the lower-is-closer rule, interleaved "
                         "(results in bench/out/table1-row-prior.{md,json})")
    args = ap.parse_args()
    seeds = [int(x) for x in args.seeds.split(",")]
    names_to_train = args.sets.split(",")
    if sorted(set(names_to_train) - set(SETS)):
        sys.exit(f"unknown training sets in --sets {args.sets}; known: {SETS}")
    if args.append and names_to_train != SETS:
        sys.exit("--append adds seeds to every row of the last table: not with --sets")
    if (args.ablate_row_channel or args.row_prior) and (args.append or args.retable):
        sys.exit("--ablate-row-channel and --row-prior write a table of their own: not with --append or --retable")
    stem = ("table1-row-ablation" if args.ablate_row_channel else "table1-row-prior" if args.row_prior
            else "table1")
    ensure_venv()
    from colmap_pairs import reconstruct_planned_pairs

    work = OUT / "table1"
    if args.retable:
        saved = json.loads((OUT / "table1.json").read_text())
        add_agreement(saved["rows"], work, saved["args"]["seeds"].split(","))
        text = table(saved["rows"], list(saved["test_sets"]), argparse.Namespace(**saved["args"]), sessions_of(saved))
        print(text)
        (OUT / "table1.md").write_text(text + "\n")
        (OUT / "table1.json").write_text(json.dumps(saved, indent=1))
        return
    binary = build() / "depthmine"
    work.mkdir(parents=True, exist_ok=True)
    data = Path(os.environ.get("DEPTHMINE_SHARED_DATA", ROOT.parent / "shared" / "data"))
    t0 = time.time()
    train_seqs = [work / "clips" / f"train{7000 + i}" for i in range(args.clips)]
    test_seqs = [work / "clips" / f"test{9000 + i}" for i in range(args.test_clips)]
    for i, seq in enumerate(train_seqs):
        synth(binary, seq, 7000 + i, SCENARIOS[i % len(SCENARIOS)], args.frames)
    for i, seq in enumerate(test_seqs):
        synth(binary, seq, 9000 + i, SCENARIOS[i % len(SCENARIOS)], args.frames)
    timings = {"render_s": time.time() - t0}
    print(f"clips rendered ({time.time() - t0:.0f} s)", flush=True)
    t = time.time()
    sets = {"YT": mine(binary, train_seqs, work / "YT", args.mine_seed),
            "YT_UF": mine(binary, train_seqs, work / "YT_UF", args.mine_seed, "--no-filter")}
    timings["mine_s"] = time.time() - t
    t = time.time()
    col_counts = {}
    if "YT_Col" in names_to_train:  # pycolmap takes minutes: only when its row is trained
        col_records = work / "YT_Col_records.jsonl"
        col_counts = reconstruct_planned_pairs(work / "YT_UF", col_records)
        sets["YT_Col"] = mine(binary, train_seqs, work / "YT_Col", args.mine_seed, "--no-filter", "--reconstructions",
                              col_records)
    timings["colmap_s"] = time.time() - t
    yt_images = count_lines(sets["YT"])
    counts = {k: count_lines(v) for k, v in sets.items()}
    counts["YT_UF-random"] = min(yt_images, counts["YT_UF"])
    print(f"mined ({time.time() - t0:.0f} s): {counts}; pycolmap: {col_counts}", flush=True)
    shutil.rmtree(work / "test_synthetic", ignore_errors=True)
    shutil.rmtree(work / "test_real", ignore_errors=True)
    tests = {"synthetic (held-out scenes)": make_test_set("synthetic", synthetic_test_frames(test_seqs), work / "test_synthetic", 1),
             "real RGB-D (NYU, ICL, TUM)": make_test_set("real", real_test_frames(data), work / "test_real", 2)}
    names = list(tests)
    rows = []
    t = time.time()
    variants = training_variants(args.ablate_row_channel, args.row_prior)
    for name in names_to_train:
        row = {"training_set": name, "images": counts[name], "runs": [],
               **{f"whdr{tag}": {n: [] for n in names} for tag, _ in variants}}
        for seed in seeds:
            index = random_subset(work / "YT_UF", yt_images, seed) if name == "YT_UF-random" else sets[name]
            for tag, flags in variants:
                model = work / f"model_{name}_seed{seed}{tag}.dmd"
                subprocess.check_call([str(binary), "depth", "train", "--train", str(index), "--out", str(model),
                                       "--minutes", str(args.minutes), "--seed", str(seed), "--no-progress", *flags])
                run = {"seed": seed, "variant": tag or "default"}
                for tname, (tindex, n) in tests.items():
                    r = json.loads(subprocess.check_output([str(binary), "depth", "eval", "--model", str(model), "--test", str(tindex), "--json"]))
                    row[f"whdr{tag}"][tname].append(r["whdr"])
                    run[tname] = r
                row["runs"].append(run)
                print(json.dumps({"training_set": name, **run}), flush=True)
        rows.append(row)
    timings["train_eval_s"] = time.time() - t
    add_agreement(rows, work, seeds)
    result = {"args": vars(args), "sessions": [{"seeds": args.seeds, "seconds": time.time() - t0, "timings": timings}],
              "pycolmap": col_counts, "test_sets": {k: v[1] for k, v in tests.items()}, "rows": rows}
    if args.append:
        result = appended(json.loads((OUT / "table1.json").read_text()), result)
    text = table(result["rows"], names, argparse.Namespace(**result["args"]), result["sessions"])
    print(text)
    (OUT / f"{stem}.md").write_text(text + "\n")
    (OUT / f"{stem}.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
