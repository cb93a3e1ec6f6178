#!/usr/bin/env python3
"""Does pseudo-labelling QANet on unlabelled real video help on real ground truth? (the
real-data issue, item 3c: cross-reconstruction consistency as pseudo-labels.)

1. The synthetic training and test sets of the shipped model (scripts/build-synthetic-set.sh:
   seeds 1000-1119 and 5000-5039), built with this version, reused when present.
2. Every real video here mined with --no-filter --save-records and a denser pair plan than the
   default (more reconstructions share a frame, so more have an agreement value); no GT is read.
3. QANet trained on the synthetic set alone and with the real videos' records pseudo-labelled
   by their consistency (`qanet train --pseudo`, each record ranked only against its video's),
   at each pseudo weight and seed.
4. Every model evaluated on the synthetic test set and on every real RGB-D set (built as
   bench/real/run.py builds them; none is trained on), per set and pooled, beside random, the
   upper bound, the best hand-made ranking and consistency alone.

Usage: python3 bench/real/pseudo.py [--seeds 0,1,2] [--weights 0.5,1,2] [--videos all|permissive]
                                   [--out bench/out/pseudo]
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build  # noqa: E402
from run import DATA, VIDEOS, qanet_sets, run  # noqa: E402

# Denser than the miner's plan of the time (one pair per 6 frames, 40 per shot): training data only;
# any frame and gaps 4–20 as in its documented run (the default plan has shared frames since).
PSEUDO_MINE_FLAGS = ["--no-filter", "--save-records", "--frames-per-pair", "2", "--max-pairs-per-shot", "120",
                     "--frame-stride", "1", "--gap", "4:20"]
EPOCHS = 8
# The real videos whose licences allow training a model that ships (BSD, MIT, Apache); KITTI,
# the CUT3R clips and apple.mp4 are non-commercial: evaluation figures only
# (../shared/data/README.md).
PERMISSIVE = ["bikes.mp4", "solidWhiteRight.mp4", "tree.avi", "carphone_pristine.mp4"]


def synthetic_sets(cli, data):
    env = {**os.environ, "DEPTHMINE": str(cli)}
    for name, n, first in [("train", 120, 1000), ("test", 40, 5000)]:
        if not (data / name / "set.jsonl").exists():
            subprocess.check_call(["bash", "scripts/build-synthetic-set.sh", str(data / name), str(n), str(first), "30"],
                                  cwd=ROOT, env=env)
    return data / "train" / "set.jsonl", data / "test" / "set.jsonl"


def mine_pseudo(cli, out, videos):
    """Records of the real videos (no GT), and per video how many have a partner."""
    files, rows = [], []
    for video in videos:
        path = DATA / "video" / video
        if not path.exists():
            continue
        folder = out / f"mine_{video.split('.')[0]}"
        shutil.rmtree(folder, ignore_errors=True)
        r = run([cli, "-q", "mine", path, "--out", folder, "--no-progress", *PSEUDO_MINE_FLAGS])
        if r.returncode not in (0, 3):
            sys.exit(f"mine {video}: {r.stderr}")
        recs = sorted((folder / "qanet-records").glob("*.jsonl"))
        manifest = json.loads(next((folder / "manifests").glob("*.json")).read_text())
        agreement = manifest["stats"].get("agreement", [])
        rows.append({"video": video, "reconstructions": manifest["stats"]["reconstructions"],
                     "with_partner": sum(a is not None for a in agreement)})
        files += recs
    return files, rows


def train(cli, out_model, train_set, seed, pseudo=(), weight=None):
    cmd = [cli, "-q", "qanet", "train", "--train", train_set, "--out", out_model, "--epochs", EPOCHS,
           "--seed", seed, "--no-progress"]
    if pseudo:
        cmd += ["--pseudo", *pseudo, "--pseudo-weight", weight]
    r = run(cmd)
    if r.returncode != 0:
        sys.exit(f"train: {r.stderr}")
    return r.stdout.strip()


def real_set_files(cli, real_dir):
    """Every real RGB-D set built as bench/real/run.py builds it: (its rows, {name: jsonl})."""
    real_dir.mkdir(parents=True, exist_ok=True)
    sets = [s for s in qanet_sets(cli, real_dir) if "skipped" not in s]
    return sets, {s["set"]: real_dir / ("pooled.jsonl" if s["set"] == "pooled" else f"{s['set']}.jsonl")
                  for s in sets}


def train_and_evaluate(cli, model, train_set, seed, test_set, real, label, pseudo=(), weight=None):
    """Trains one model and evaluates it on the synthetic test set and every real set."""
    row = {"log": train(cli, model, train_set, seed, pseudo, weight), "synthetic": evaluate(cli, model, test_set)}
    row.update({name: evaluate(cli, model, jsonl) for name, jsonl in real.items()})
    print(f"{label} seed {seed}: synthetic {row['synthetic']['gap_share']:.3f}, "
          f"real pooled {row.get('pooled', {}).get('gap_share', float('nan')):.3f}", flush=True)
    return row


def gap_share_rows(results, names):
    """Markdown rows: per model, the mean (min–max) gap share over its seeds on each set (one run: its value)."""
    md = []
    for name, rows in results.items():
        cells = []
        for n in names:
            v = [r[n]["gap_share"] for r in rows if n in r and r[n].get("gap_share") is not None]
            cells.append("—" if not v else f"{v[0]:.3f}" if len(v) == 1
                         else f"{statistics.fmean(v):.3f} ({min(v):.3f}–{max(v):.3f})")
        md.append(f"| {name} | " + " | ".join(cells) + " |")
    return md


def evaluate(cli, model, data):
    r = run([cli, "qanet", "eval", "--model", model, "--data", data, "--json"])
    if r.returncode != 0:
        sys.exit(f"eval {data}: {r.stderr}")
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--weights", default="0.5,1,2")
    ap.add_argument("--data", type=Path, default=ROOT / "target" / "qanet-data")
    ap.add_argument("--out", type=Path, default=OUT / "pseudo")
    ap.add_argument("--videos", choices=["all", "permissive"], default="all",
                    help="pseudo-label every real video, or only those a shipped model may be trained on")
    ap.add_argument("--tables-only", action="store_true", help="print the tables of the last run's results.json")
    args = ap.parse_args()
    if args.tables_only:
        r = json.loads((args.out / "results.json").read_text())
        print(markdown(r["mined"], r["sets"], r["results"]))
        return
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    train_set, test_set = synthetic_sets(cli, args.data)
    sets, real = real_set_files(cli, args.out / "real_sets")
    pseudo, mined = mine_pseudo(cli, args.out, VIDEOS if args.videos == "all" else PERMISSIVE)
    variants = [("GT only", None)] + [(f"+ pseudo × {w}", w) for w in args.weights.split(",")]
    results = {}
    for name, weight in variants:
        for seed in args.seeds.split(","):
            model = args.out / f"model_{'gt' if weight is None else 'w' + weight}_s{seed}.json"
            row = train_and_evaluate(cli, model, train_set, seed, test_set, real, name,
                                     pseudo if weight else (), weight)
            results.setdefault(name, []).append(row)
    (args.out / "results.json").write_text(json.dumps({"mined": mined, "sets": sets, "results": results}, indent=1))
    print(markdown(mined, sets, results))


def markdown(mined, sets, results):
    names = ["synthetic"] + [s["set"] for s in sets]
    md = ["### Records mined for pseudo-labels (no GT read)", "",
          "| video | reconstructions | with a partner |", "|---|---|---|"]
    md += [f"| {m['video']} | {m['reconstructions']} | {m['with_partner']} |" for m in mined]
    md += ["", "### Gap share of each QANet (mean over seeds; min–max)", "",
           "| model | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    md += gap_share_rows(results, names)
    md += ["", "### Baselines on the same sets (gap share)", "",
           "| ranking | " + " | ".join(names[1:]) + " |", "|---|" + "---|" * (len(names) - 1)]
    first = next(iter(results.values()))[0]

    def gap(auc, e):
        span = e["auc_upper"] - e["auc_random"]
        return (auc - e["auc_random"]) / span if span > 1e-9 else float("nan")

    baselines = sorted(first[names[1]]["baselines"]) if len(names) > 1 else []
    for b in baselines:
        md.append(f"| {b} | " + " | ".join(f"{gap(first[n]['baselines'][b], first[n]):.3f}" for n in names[1:]) + " |")
    md.append("| consistency (no GT; only the records with a partner) | " + " | ".join(
        f"{s['consistency']['rankings']['consistency']['gap_share']:.3f}" if "rankings" in s.get("consistency", {})
        else "—" for s in sets) + " |")
    md.append("| QANet on that subset (shipped) | " + " | ".join(
        f"{s['consistency']['rankings']['qanet']['gap_share']:.3f}" if "rankings" in s.get("consistency", {})
        else "—" for s in sets) + " |")
    md.append("| shipped QANet (all records) | " + " | ".join(
        f"{s['gap_share']:.3f}" if s.get("gap_share") is not None else "—" for s in sets) + " |")
    return "\n".join(md)


if __name__ == "__main__":
    main()
