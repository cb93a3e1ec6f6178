#!/usr/bin/env python3
"""QANet's score and the cross-reconstruction agreement (no GT) as one ranking, weighted on
renders only (the real-data issue, item 3c: "whether adding it helps the real AUC"), and what
the keep rules keep on the real RGB-D sets here against what any rule could (the oracle:
records ranked by their own GT figures), counted as the mining GT test counts written pairs:
`gt_quality.ordered_pairs`, the GT agreement of the pairs the miner's depth-order rule orders.

Per model (the shipped one and, when present, bench/out/cues/full_seed*.json: the same recipe
over training seeds), `qanet consistency --out` gives every record's score and agreement on the
compressed validation renders, the synthetic test set and every real RGB-D set. On the
validation renders' records with a partner the score and the agreement are standardised (their
mean and deviation there) and the weight w of key = z(score) + w · z(agreement) is the one of
0, 0.1, …, 3 that ranks them best (gap share); that key is then judged on the test set and the
real sets, beside the score alone, the agreement alone and the miner's unweighted rank fusion
(`--rank-by fused`). Nothing real chooses anything. Only records with a partner are ranked (the
others have no agreement), so the score's column can differ from `qanet eval`'s on the full set.

A diagnostic row ranks the score within each set (z-scores per sequence, no GT) before adding
the agreement. Renders do not choose it (their sequences differ in quality for real, so it
loses there), so it is not a rule to ship: it says how much of the real shortfall is the
score's level moving between real sets.

Usage: python3 bench/real/stack.py [--data target/qanet-data] [--models M1,M2,…] [--out bench/out/stack]
--data: the folder scripts/train-default-qanet.sh fills (its val-h264-crf28 and test sets).
"""
import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build  # noqa: E402
from cues import gap_share  # noqa: E402
from pseudo import real_set_files  # noqa: E402
from run import run  # noqa: E402

WEIGHTS = [k / 10 for k in range(31)]
DEFAULT_TAU = 5.61  # depthmine_mine::MineOptions::DEFAULT_THRESHOLD, the shipped model's τ
TOP = 0.3
REAL = ["nyu_kinect_5", "tum_fr1_desk_9", "sun3d_5", "pooled"]


def per_record(cli, model, data, out):
    """Every record of `data` with a partner and GT quality: score, agreement, quality, sequence."""
    path = out / "per_record.jsonl"
    r = run([cli, "-q", "qanet", "consistency", "--model", model, "--data", data, "--out", path, "--json"])
    if r.returncode != 0:
        sys.exit(f"consistency {data}: {r.stderr}")
    records = [json.loads(line) for line in Path(data).read_text().splitlines()]
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    return [{**x, "sequence": records[x["record"]]["sequence"],
             "ordered_pairs": (records[x["record"]].get("gt_quality") or {}).get("ordered_pairs")}
            for x in rows if x["agreement"] is not None and x["gt_quality"] is not None]


def z(values, mean=None, std=None):
    mean = statistics.fmean(values) if mean is None else mean
    std = (statistics.pstdev(values) or 1.0) if std is None else std
    return [(v - mean) / std for v in values]


def per_sequence(rows, values_of):
    """`values_of(indices)` computed within each sequence's rows, put back in the rows' order."""
    out = [0.0] * len(rows)
    for s in {r["sequence"] for r in rows}:
        idx = [i for i, r in enumerate(rows) if r["sequence"] == s]
        for i, v in zip(idx, values_of(idx)):
            out[i] = v
    return out


def within_sequence_z(rows):
    """Each record's score standardised among its own sequence's records."""
    return per_sequence(rows, lambda idx: z([rows[i]["qanet_score"] for i in idx]))


def normalised_ranks(v):
    """As depthmine_qanet::consistency: mean ranks of ties, scaled to [0, 1]."""
    order = sorted(range(len(v)), key=lambda i: v[i])
    ranks = [0.0] * len(v)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and v[order[j + 1]] == v[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2
        i = j + 1
    return [r / max(len(v) - 1, 1) for r in ranks]


class Stack:
    """z(score) + w · z(agreement) with the standardisation and w fitted on validation renders."""

    def __init__(self, val, score_of):
        self.score_of = score_of
        s, a = score_of(val), [r["agreement"] for r in val]
        self.s = (statistics.fmean(s), statistics.pstdev(s) or 1.0)
        self.a = (statistics.fmean(a), statistics.pstdev(a) or 1.0)
        q = [r["gt_quality"] for r in val]
        fits = [(gap_share(self.key(val, w), q), w) for w in WEIGHTS]
        self.val_gap, self.w = max(fits)
        self.val_gap_score_only = fits[0][0]

    def key(self, rows, w=None):
        w = self.w if w is None else w
        return [x + w * y for x, y in zip(z(self.score_of(rows), *self.s), z([r["agreement"] for r in rows], *self.a))]


def top(rows, key, fraction=TOP):
    """The top `fraction` (rounded up) of each sequence's rows by `key` (ties in input order)."""
    kept = []
    for seq in dict.fromkeys(r["sequence"] for r in rows):
        idx = sorted((i for i, r in enumerate(rows) if r["sequence"] == seq), key=lambda i: (-key[i], i))
        kept += idx[:max(1, -(-len(idx) * int(fraction * 100) // 100))]
    return sorted(kept)


def keep_rule_rows(sets):
    """Per real set, what each keep rule keeps and how well: the mean over kept records of the
    GT agreement of the pairs the miner could write from them (`gt_quality.ordered_pairs`) and
    of the GT quality (all pairs), and the share of records kept (yield)."""
    md = ["| set | rule | records kept | yield | ordered-pair GT agreement | GT quality (all pairs) |",
          "|---|---|---|---|---|---|"]
    for name, rows in sets.items():
        rows = [r for r in rows if r["ordered_pairs"] is not None]
        if not rows:
            continue
        score = [r["qanet_score"] for r in rows]
        # Fused within each sequence, as the miner fuses within a video.
        fused = per_sequence(rows, lambda idx: [(x + y) / 2 for x, y in zip(
            normalised_ranks([score[i] for i in idx]), normalised_ranks([rows[i]["agreement"] for i in idx]))])
        rules = [("all (--no-filter)", list(range(len(rows)))),
                 (f"default τ (score ≥ {DEFAULT_TAU})", [i for i, s in enumerate(score) if s >= DEFAULT_TAU]),
                 (f"top {TOP:.0%} per sequence by score", top(rows, score)),
                 (f"top {TOP:.0%} per sequence, fused (--rank-by fused)", top(rows, fused)),
                 (f"oracle: top {TOP:.0%} per sequence by ordered-pair GT agreement",
                  top(rows, [r["ordered_pairs"] for r in rows]))]
        for label, kept in rules:
            op = [rows[i]["ordered_pairs"] for i in kept]
            q = [rows[i]["gt_quality"] for i in kept]
            cells = ([f"{statistics.fmean(op):.3f}", f"{statistics.fmean(q):.3f}"] if kept else ["—", "—"])
            md.append(f"| {name} | {label} | {len(kept)} | {len(kept) / len(rows):.0%} | " + " | ".join(cells) + " |")
    return md


def oracle_rows(sets):
    """What a perfect ranking keeps on each real set: its best record and the top 30 %'s mean."""
    md = ["| set | records with a partner | mean GT quality | best record | oracle top 30 % (mean) | records ≥ 0.9 | ≥ 0.95 |",
          "|---|---|---|---|---|---|---|"]
    for name, rows in sets.items():
        q = sorted((r["gt_quality"] for r in rows), reverse=True)
        k = max(1, -(-3 * len(q) // 10))
        md.append(f"| {name} | {len(q)} | {statistics.fmean(q):.3f} | {q[0]:.3f} | {statistics.fmean(q[:k]):.3f} | "
                  f"{sum(x >= 0.9 for x in q)} | {sum(x >= 0.95 for x in q)} |")
    return md


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=ROOT / "target" / "qanet-data")
    ap.add_argument("--models", help="comma-separated model files (default: shipped + bench/out/cues/full_seed*.json)")
    ap.add_argument("--out", type=Path, default=OUT / "stack")
    args = ap.parse_args()
    val_set, test_set = args.data / "val-h264-crf28" / "set.jsonl", args.data / "test" / "set.jsonl"
    if not (val_set.exists() and test_set.exists()):
        sys.exit(f"{args.data}: no val-h264-crf28/ and test/ sets; run scripts/train-default-qanet.sh {args.data}")
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    _, real_files = real_set_files(cli, args.out / "real_sets")
    shipped = ROOT / "models" / "qanet-default.json"
    models = ([Path(m) for m in args.models.split(",")] if args.models
              else [shipped, *sorted((OUT / "cues").glob("full_seed*.json"))])
    names = ["synthetic test", *REAL]
    labels = ["score", "agreement", "rank fusion (`--rank-by fused`)", "score + w · agreement (w from renders)",
              "diagnostic: score z-scored within each sequence + w · agreement (w from renders)"]
    table = {label: [] for label in labels}
    fitted, oracle, first = [], None, None
    for model in models:
        sets = {"synthetic test": per_record(cli, model, test_set, args.out)}
        sets.update({n: per_record(cli, model, real_files[n], args.out) for n in REAL if n in real_files})
        oracle = oracle or {n: sets[n] for n in REAL if n in sets}
        first = first or {n: sets[n] for n in [*REAL, "synthetic test"] if n in sets}
        val = per_record(cli, model, val_set, args.out)
        raw = Stack(val, lambda rows: [r["qanet_score"] for r in rows])
        within = Stack(val, within_sequence_z)
        fitted.append({"model": model.name, "w": raw.w, "val_gap": raw.val_gap, "val_gap_score": raw.val_gap_score_only,
                       "w_within": within.w, "val_gap_within": within.val_gap})
        row = {label: {} for label in labels}
        for n, rows in sets.items():
            q = [r["gt_quality"] for r in rows]
            score, agreement = [r["qanet_score"] for r in rows], [r["agreement"] for r in rows]
            fused = [(x + y) / 2 for x, y in zip(normalised_ranks(score), normalised_ranks(agreement))]
            for label, key in zip(labels, [score, agreement, fused, raw.key(rows), within.key(rows)]):
                row[label][n] = gap_share(key, q)
        for label in labels:
            table[label].append(row[label])
        print(f"{model.name}: w {raw.w:.1f} (validation gap share {raw.val_gap:.3f}, score alone "
              f"{raw.val_gap_score_only:.3f}); " + ", ".join(f"{n} {row[labels[3]][n]:.3f}" for n in names), flush=True)
    md = [f"Gap share of the random→upper AUC gap on the records with a partner, mean (min–max) over {len(models)} "
          f"model(s): {', '.join(m.name for m in models)}.", "",
          "| ranking | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for label, rows in table.items():
        cells = []
        for n in names:
            v = [r[n] for r in rows if r.get(n) is not None]
            cells.append("—" if not v else f"{v[0]:.3f}" if len(v) == 1
                         else f"{statistics.fmean(v):.3f} ({min(v):.3f}–{max(v):.3f})")
        md.append(f"| {label} | " + " | ".join(cells) + " |")
    md += ["", "Weights chosen on the validation renders (gap share there: the key, the score alone):", ""]
    md += [f"- {f['model']}: w {f['w']:.1f} ({f['val_gap']:.3f} vs {f['val_gap_score']:.3f}); within-sequence "
           f"variant w {f['w_within']:.1f} ({f['val_gap_within']:.3f})" for f in fitted]
    md += ["", "What any keep rule could reach (records ranked by their own GT quality):", "", *oracle_rows(oracle)]
    md += ["", f"Keep rules of the shipped model on the real sets (records with a partner; {models[0].name}):", "",
           *keep_rule_rows(first)]
    (args.out / "stack.md").write_text("\n".join(md) + "\n")
    (args.out / "stack.json").write_text(json.dumps({"fitted": fitted, "table": table}, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
