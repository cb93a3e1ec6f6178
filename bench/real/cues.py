#!/usr/bin/env python3
"""Which QANet cues carry from renders to real footage, and how much the shipped recipe's
training seed alone moves the real figures (the real-data issue): QANet trained on the shipped
recipe's records (scripts/train-default-qanet.sh: renders through H.264 at CRF 28) without each
given cue (`qanet train --ablate`, the paper's Table 3) and in full, over several training seeds,
each evaluated on the synthetic test set and on every real RGB-D set (built as bench/real/run.py
builds them); then the full models of all seeds as one ensemble (each model's scores
standardised by their mean and deviation on the validation renders, then averaged: no GT and no
real data chooses anything), against the mean of its members.

Usage: python3 bench/real/cues.py [--data target/qanet-data] [--seeds 0,1,2] [--variants full,reproj,sampson]
                                  [--out bench/out/cues]
--data: the folder scripts/train-default-qanet.sh fills (run here when its records are missing,
~10 min); variants: full, depth (full plus the depth cue beyond the paper, `qanet train
--depth-cue`) or any of 2d, sampson, angle, focal, reproj (full without it). ~70 s of training
per model.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build  # noqa: E402
from pseudo import EPOCHS, evaluate, gap_share_rows, real_set_files  # noqa: E402
from run import run  # noqa: E402

CUES = ["2d", "sampson", "angle", "focal", "reproj"]
SHIPPED = "shipped model (one seed of this recipe, an earlier build)"


def recipe_sets(cli, data, out):
    """The shipped recipe's training, validation and test records (made by its script if missing)."""
    sets = {"train": data / "train-h264-crf28" / "set.jsonl", "val": data / "val-h264-crf28" / "set.jsonl",
            "test": data / "test" / "set.jsonl"}
    if not all(p.exists() for p in sets.values()):
        env = {**os.environ, "DEPTHMINE": str(cli), "MODEL_OUT": str(out / "recipe.json")}
        subprocess.check_call(["bash", "scripts/train-default-qanet.sh", str(data)], cwd=ROOT, env=env)
    return sets


def train(cli, model, train_set, seed, variant):
    """Trains `model` unless a file of that name is there (a rerun keeps the models it has)."""
    if model.exists():
        return
    ablate = {"full": [], "depth": ["--depth-cue"]}.get(variant, ["--ablate", variant])
    r = run([cli, "-q", "qanet", "train", "--train", train_set, "--out", model, "--epochs", EPOCHS, "--seed", seed,
             "--no-progress", *ablate])
    if r.returncode != 0:
        sys.exit(f"train {variant} seed {seed}: {r.stderr}")


def scores(cli, model, data, out):
    """QANet's score and the GT quality of every record of `data`, in file order."""
    scored = out / "scored.jsonl"
    r = run([cli, "-q", "qanet", "score", "--model", model, "--data", data, "--out", scored])
    if r.returncode != 0:
        sys.exit(f"score {data}: {r.stderr}")
    rows = [json.loads(line) for line in scored.read_text().splitlines()]
    return [x["qanet_score"] for x in rows], [x["gt_quality"]["mean"] for x in rows]


def gap_share(score, quality):
    """As depthmine_qanet::ranking::evaluate_ranking: the mean GT quality of the top n % (ties in
    input order), n = 1..100, its mean against the upper bound's and random's. The top n % holds
    round(n % of the records) rounded half away from zero, as Rust's `f64::round` (not Python's
    `round`, which rounds half to even: 5 % of 10 records would then be none instead of one)."""
    def auc(key):
        order = sorted(range(len(quality)), key=lambda i: (-key[i], i))
        prefix = [0.0]
        for i in order:
            prefix.append(prefix[-1] + quality[i])
        n = len(quality)
        return sum(prefix[k] / k for k in (min(max(math.floor(p / 100 * n + 0.5), 1), n) for p in range(1, 101)))
    upper, rand = auc(quality), 100 * statistics.fmean(quality)
    return (auc(score) - rand) / (upper - rand) if upper > rand and len(set(quality)) > 1 else None


def ensemble(cli, models, val_set, sets, out):
    """Gap share per set of the members' standardised scores, averaged."""
    norm = {}
    for m in models:
        s, _ = scores(cli, m, val_set, out)
        norm[m] = (statistics.fmean(s), statistics.pstdev(s) or 1.0)
    row = {}
    for name, data in sets.items():
        members = []
        for m in models:
            s, quality = scores(cli, m, data, out)
            members.append([(x - norm[m][0]) / norm[m][1] for x in s])
        row[name] = {"gap_share": gap_share([statistics.fmean(v) for v in zip(*members)], quality)}
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=ROOT / "target" / "qanet-data")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--variants", default="full,reproj,sampson")
    ap.add_argument("--out", type=Path, default=OUT / "cues")
    args = ap.parse_args()
    variants = args.variants.split(",")
    if any(v not in ("full", "depth") and v not in CUES for v in variants):
        sys.exit(f"variants: full, depth or any of {', '.join(CUES)}")
    seeds = [int(s) for s in args.seeds.split(",")]
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    recipe = recipe_sets(cli, args.data, args.out)
    _, real = real_set_files(cli, args.out / "real_sets")
    sets = {"synthetic": recipe["test"], **real}
    shipped = ROOT / "models" / "qanet-default.json"
    results = {SHIPPED: [{name: evaluate(cli, shipped, data) for name, data in sets.items()}]}
    for variant in variants:
        label = {"full": "full", "depth": "full + depth cue"}.get(variant, f"-{variant}")
        for seed in seeds:
            model = args.out / f"{variant}_seed{seed}.json"
            train(cli, model, recipe["train"], seed, variant)
            row = {name: evaluate(cli, model, data) for name, data in sets.items()}
            results.setdefault(label, []).append(row)
            print(f"{label} seed {seed}: " + ", ".join(f"{n} {row[n]['gap_share']:.3f}" for n in sets
                                                          if row[n].get("gap_share") is not None), flush=True)
    if "full" in variants and len(seeds) > 1:
        models = [args.out / f"full_seed{s}.json" for s in seeds]
        results[f"ensemble of the {len(seeds)} full models"] = [ensemble(cli, models, recipe["val"], sets, args.out)]
    # Sets of one or two records have no meaningful gap share (ICL, the TUM pairs and the fr2 pair).
    names = [n for n, e in results[SHIPPED][0].items() if e["records"] > 2]
    md = [f"QANet gap share, mean (min–max) over training seeds {args.seeds}; the shipped recipe's records "
          f"({EPOCHS} epochs).", "",
          "| model | " + " | ".join(names) + " |", "|---|" + "---|" * len(names), *gap_share_rows(results, names)]
    (args.out / "cues.md").write_text("\n".join(md) + "\n")
    (args.out / "cues.json").write_text(json.dumps(results, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
