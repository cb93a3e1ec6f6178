#!/usr/bin/env python3
"""QANet's score plus the cross-reconstruction agreement, with the weight chosen on real data: each
real RGB-D set judged by a key fitted on the other real sets only (leave one set out), the way
the real-data issue allows real data to calibrate ("each set left out of anything calibrated on
it"). bench/real/stack.py fits the same key, z(score) + w · z(agreement), on validation renders
alone; this script asks what real calibration adds, on the same records.

For every real set here with records that have a partner (the agreement needs one): the
standardisation (mean and deviation of score and agreement) and w (0, 0.1, …, 3, by gap share)
come from the other sets' records pooled; the key is then judged on the left-out set (gap share
of the random→upper AUC gap, and the top 30 % per sequence as the miner's relative rule keeps
it: the GT agreement of the pairs the miner could write from them, `gt_quality.ordered_pairs`).
The pooled row ranks every set's records by the key its own fit gave them. The within-sequence
variant standardises the score among its sequence's records first (no GT), as stack.py's
diagnostic row, here with its weight fitted on real sets too.

With --synthetic-test SET.jsonl (the shipped model's clean test set: scripts/build-synthetic-set.sh
target/qanet-data/test 40 5000 30, 4 min) the key fitted on all the real sets is also judged on
renders, which the real-data issue asks to stay ≥ 0.9.

Usage: python3 bench/real/loso.py [--model models/qanet-default.json [MODEL …]] [--synthetic-test SET.jsonl]
       [--out bench/out/loso]
Results: OUT/loso.{md,json} (1 min); with several models (e.g. training seeds) OUT/<model>/loso.*
for each and OUT/summary.md, the mean (min–max) over them. Needs only the binary and ../shared/data.
"""
import argparse
import json
import random
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build  # noqa: E402
from cues import gap_share  # noqa: E402
from pseudo import gap_share_rows, real_set_files  # noqa: E402
from stack import TOP, Stack, per_record, top, within_sequence_z  # noqa: E402

VARIANTS = {"score + w · agreement": lambda rows: [r["qanet_score"] for r in rows],
            "score z-scored within each sequence + w · agreement": within_sequence_z}


BOOTSTRAP = 1000


def interval(key, quality, seed=0):
    """95 % interval of the gap share over records resampled with replacement (seeded), as
    `qanet eval --bootstrap` does for the score."""
    rng, n, shares = random.Random(seed), len(key), []
    for _ in range(BOOTSTRAP):
        idx = [rng.randrange(n) for _ in range(n)]
        g = gap_share([key[i] for i in idx], [quality[i] for i in idx])
        if g is not None:
            shares.append(g)
    shares.sort()
    return (shares[int(0.025 * len(shares))], shares[int(0.975 * len(shares)) - 1]) if shares else None


def mean_of(rows, kept, field):
    v = [rows[i][field] for i in kept if rows[i][field] is not None]
    return statistics.fmean(v) if v else None


def analyse(cli, model, files, synthetic_test, out):
    """Every variant's per-set figures for one model (None when fewer than two real sets have records with a partner)."""
    sets = {n: per_record(cli, model, f, out) for n, f in files.items() if n != "pooled"}
    sets = {n: rows for n, rows in sets.items() if len(rows) >= 2}
    if len(sets) < 2:
        return None
    synthetic = per_record(cli, model, synthetic_test, out) if synthetic_test else None
    results = {}
    for label, score_of in VARIANTS.items():
        per_set, pooled_key, pooled_rows = {}, [], []
        for test, rows in sets.items():
            train = [r for n, other in sets.items() if n != test for r in other]
            fit = Stack(train, score_of)
            key = fit.key(rows)
            q = [r["gt_quality"] for r in rows]
            score = [r["qanet_score"] for r in rows]
            kept = {"score": top(rows, score), "key": top(rows, key),
                    "oracle": top(rows, [r["ordered_pairs"] if r["ordered_pairs"] is not None else -1 for r in rows])}
            per_set[test] = {"records": len(rows), "w": fit.w, "train_gap": fit.val_gap,
                             "gap_score": gap_share(score, q), "gap_agreement": gap_share([r["agreement"] for r in rows], q),
                             "gap_key": gap_share(key, q),
                             "top_ordered_pairs": {k: mean_of(rows, v, "ordered_pairs") for k, v in kept.items()},
                             "all_ordered_pairs": mean_of(rows, range(len(rows)), "ordered_pairs")}
            pooled_key += key
            pooled_rows += rows
        q = [r["gt_quality"] for r in pooled_rows]
        per_set["pooled"] = {"records": len(pooled_rows), "w": None,
                             "gap_score": gap_share([r["qanet_score"] for r in pooled_rows], q),
                             "gap_agreement": gap_share([r["agreement"] for r in pooled_rows], q),
                             "gap_key": gap_share(pooled_key, q),
                             "interval_score": interval([r["qanet_score"] for r in pooled_rows], q),
                             "interval_key": interval(pooled_key, q)}
        if synthetic is not None:
            fit = Stack([r for other in sets.values() for r in other], score_of)
            q = [r["gt_quality"] for r in synthetic]
            per_set[SYNTHETIC] = {
                "records": len(synthetic), "w": fit.w, "gap_score": gap_share([r["qanet_score"] for r in synthetic], q),
                "gap_agreement": gap_share([r["agreement"] for r in synthetic], q),
                "gap_key": gap_share(fit.key(synthetic), q)}
        results[label] = per_set
    return results


SYNTHETIC = "synthetic test (key fitted on every real set)"


def report(model, results):
    """One model's tables as Markdown."""
    cell = lambda v: "—" if v is None else f"{v:.3f}"  # noqa: E731
    md = [f"Leave one real set out ({model.name}; records with a partner): the key's standardisation and w "
          "fitted on the other real sets, judged on the left-out one. Gap share of the random→upper AUC gap; "
          f"top {TOP:.0%} per sequence: mean ordered-pair GT agreement of what it keeps.", ""]
    for label, per_set in results.items():
        md += [f"**{label}**", "",
               "| set | records | w (fitted on the others) | gap share: score | agreement | key | "
               f"top {TOP:.0%} by score | by key | oracle | all |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        for n, r in per_set.items():
            t = r.get("top_ordered_pairs", {})
            md.append(f"| {n} | {r['records']} | {'—' if r['w'] is None else format(r['w'], '.1f')} | {cell(r['gap_score'])} | "
                      f"{cell(r['gap_agreement'])} | {cell(r['gap_key'])} | {cell(t.get('score'))} | "
                      f"{cell(t.get('key'))} | {cell(t.get('oracle'))} | {cell(r.get('all_ordered_pairs'))} |")
        pooled = per_set["pooled"]
        md += ["", f"Pooled, 95 % interval over {BOOTSTRAP} resamplings of the records: score "
               + "–".join(f"{v:.3f}" for v in pooled["interval_score"]) + ", key "
               + "–".join(f"{v:.3f}" for v in pooled["interval_key"]) + ".", ""]
    return md


def summary(per_model):
    """Several models (e.g. training seeds): per variant, the mean (min–max) gap share of the
    score, the agreement and the key on each set."""
    md = [f"Leave one real set out, {len(per_model)} models ({', '.join(m.name for m in per_model)}): "
          "gap share mean (min–max) over the models.", ""]
    for label in VARIANTS:
        names = list(next(iter(per_model.values()))[label])
        rows = {what: [{n: {"gap_share": r[label][n][f"gap_{what}"]} for n in names} for r in per_model.values()]
                for what in ("score", "agreement", "key")}
        md += [f"**{label}**", "", "| ranking | " + " | ".join(names) + " |", "|---|" + "---|" * len(names),
               *gap_share_rows(rows, names), ""]
    return md


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, nargs="+", default=[ROOT / "models" / "qanet-default.json"])
    ap.add_argument("--synthetic-test", type=Path, help="a synthetic QANet set to judge the all-real key on")
    ap.add_argument("--out", type=Path, default=OUT / "loso")
    args = ap.parse_args()
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    _, files = real_set_files(cli, args.out / "real_sets")
    per_model = {}
    for model in args.model:
        out = args.out if len(args.model) == 1 else args.out / model.stem
        out.mkdir(parents=True, exist_ok=True)
        results = analyse(cli, model, files, args.synthetic_test, out)
        if results is None:
            sys.exit("fewer than two real sets with partnered records: nothing to leave out")
        md = report(model, results)
        (out / "loso.md").write_text("\n".join(md))
        (out / "loso.json").write_text(json.dumps(results, indent=1))
        print("\n".join(md), flush=True)
        per_model[model] = results
    if len(per_model) > 1:
        md = summary(per_model)
        (args.out / "summary.md").write_text("\n".join(md))
        print("\n".join(md))


if __name__ == "__main__":
    main()
