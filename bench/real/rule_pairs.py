#!/usr/bin/env python3
"""Are the reconstructed depth orders that contradict "the lower point is closer" right? The
depth network trained on mined real video does not beat that rule on real frames, and the mined
real pairs contradict the rule more often (34–41 %) than the real test frames' GT does (31 %;
docs/benchmarks.md, Table 1 on real footage). Those contradicting pairs are the only ones that
teach a network anything beyond the rule; the real RGB-D sets here tell how often they are right.

For every record of the real RGB-D sets that bench/real/run.py builds (`qanet build-set`, sets
with per-frame depth in the simple, 7-Scenes or TUM layout), every pair of its points with a
valid GT depth at the nearest pixel of the first view, on different rows, whose reconstructed
depths and GT depths both differ by ≥ 2 % (the miner's margin; not its sampling or its
triangulation-uncertainty test): how often the rule contradicts the reconstruction's order and
GT's, and the GT agreement of the pairs whose reconstructed order agrees with the rule and of
those that contradict it. For all records, and for the top 30 % of each set by QANet score (what
`mine --keep-top-fraction 0.3` would keep).

The same rule as a GT-free ranking of reconstructions: each record ranked by the share of its own
point pairs (reconstructed depths ≥ 2 % apart, different rows) whose order agrees with the rule,
judged like QANet's score (gap share of the random→upper AUC gap of GT quality), per set and
pooled over the sets with more than one record, beside the score's.

Usage: python3 bench/real/rule_pairs.py [--model models/qanet-default.json] [--out bench/out/rule_pairs]
Results: OUT/rule_pairs.{md,json} (2 min; OpenCV from bench/.venv reads the depth images).
"""
import argparse
import itertools
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build, ensure_venv  # noqa: E402
from cues import gap_share  # noqa: E402
from pseudo import real_set_files  # noqa: E402
from run import DATA, RGBD_SETS  # noqa: E402
from run import run as run_cli  # noqa: E402

MARGIN = 1.02
TOP = 0.3


def tum_entries(path):
    return [line.split() for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]


def depth_files(folder, layout):
    """frame number (as `qanet build-set` writes it in `frames`) → depth image, per layout."""
    if layout == "simple":
        return lambda n: next((folder / "depth" / f"{n}{ext}" for ext in (".pgm", ".png")
                               if (folder / "depth" / f"{n}{ext}").exists()), None)
    if layout == "7scenes":
        return lambda n: folder / f"frame-{n:06d}.depth.png"
    if layout == "tum":  # frames index rgb.txt; depth is the nearest depth.txt entry in time
        rgb, depth = tum_entries(folder / "rgb.txt"), tum_entries(folder / "depth.txt")
        return lambda n: folder / min(depth, key=lambda e: abs(float(e[0]) - float(rgb[n][0])))[1]
    return None


def rule_order(ya, da, yb, db):
    """Whether depths da and db at rows ya and yb are ordered as "the lower point is closer" says
    (the higher point farther); None when they share a row or are < 2 % apart."""
    if ya == yb or max(da, db) / min(da, db) < MARGIN:
        return None
    return (da > db) == (ya < yb)


def tally(records, depth_of):
    import cv2

    t = {"pairs": 0, "rule_contradicts_reconstruction": 0, "rule_contradicts_gt": 0,
         "agreeing": 0, "agreeing_right": 0, "contradicting": 0, "contradicting_right": 0}
    for r in records:
        path = depth_of(r["frames"][0])
        gt = None if path is None else cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if gt is None:
            continue
        h, w = gt.shape[:2]
        points = []
        for p in r["points"]:
            x, y = int(round(p["x1"])), int(round(p["y1"]))
            if p.get("depth1") and p["depth1"] > 0 and 0 <= x < w and 0 <= y < h and gt[y, x] > 0:
                points.append((p["y1"], p["depth1"], float(gt[y, x])))
        for (ya, da, ga), (yb, db, gb) in itertools.combinations(points, 2):
            agrees, gt_agrees = rule_order(ya, da, yb, db), rule_order(ya, ga, yb, gb)
            if agrees is None or gt_agrees is None:
                continue
            t["pairs"] += 1
            t["rule_contradicts_reconstruction"] += not agrees
            t["rule_contradicts_gt"] += not gt_agrees
            kind = "agreeing" if agrees else "contradicting"
            t[kind] += 1
            # Reconstruction and GT order the pair alike exactly when both agree with the rule or neither does.
            t[kind + "_right"] += agrees == gt_agrees
    return t


def rule_agreement(record):
    """Share of the record's point pairs (reconstructed depths ≥ 2 % apart, different rows) whose
    reconstructed order says the higher point is farther (0.5 without such a pair)."""
    points = [(p["y1"], p["depth1"]) for p in record["points"] if p.get("depth1") and p["depth1"] > 0]
    orders = [o for (ya, da), (yb, db) in itertools.combinations(points, 2) if (o := rule_order(ya, da, yb, db)) is not None]
    return sum(orders) / len(orders) if orders else 0.5


def fmt(v):
    return "—" if v is None else f"{v:.3f}"


def pct(a, b):
    return f"{100 * a / b:.1f} %" if b else "—"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=ROOT / "models" / "qanet-default.json")
    ap.add_argument("--out", type=Path, default=OUT / "rule_pairs")
    args = ap.parse_args()
    ensure_venv()
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    _, files = real_set_files(cli, args.out / "real_sets")
    md = ["| set | records | point pairs | the rule contradicts the reconstruction | the rule contradicts GT | "
          "GT agreement: pairs agreeing with the rule | pairs contradicting it |", "|---|---|---|---|---|---|---|"]
    results, pooled, ranked = {}, {}, {}
    row = lambda label, n, t: (  # noqa: E731
        f"| {label} | {n} | {t['pairs']} | {pct(t['rule_contradicts_reconstruction'], t['pairs'])} | "
        f"{pct(t['rule_contradicts_gt'], t['pairs'])} | {pct(t['agreeing_right'], t['agreeing'])} | "
        f"{pct(t['contradicting_right'], t['contradicting'])} |")
    for name, folder, flags in RGBD_SETS:
        layout = flags[flags.index("--format") + 1]
        depth_of = depth_files(DATA / folder, layout) if isinstance(folder, str) else None
        if name not in files or depth_of is None:
            continue
        records = [json.loads(line) for line in files[name].read_text().splitlines()]
        scores_path = args.out / f"{name}.scores.jsonl"
        r = run_cli([cli, "-q", "qanet", "consistency", "--model", args.model, "--data", files[name],
                     "--out", scores_path, "--json"])
        if r.returncode != 0:
            sys.exit(f"consistency {name}: {r.stderr}")
        score = {x["record"]: x["qanet_score"] for x in map(json.loads, scores_path.read_text().splitlines())}
        order = sorted(range(len(records)), key=lambda i: -score.get(i, -math.inf))
        top = [records[i] for i in order[:max(1, math.ceil(TOP * len(records)))]]
        graded = [i for i, rec in enumerate(records) if (rec.get("gt_quality") or {}).get("mean") is not None]
        ranked[name] = ([rule_agreement(records[i]) for i in graded], [score.get(i, -math.inf) for i in graded],
                        [records[i]["gt_quality"]["mean"] for i in graded])
        for label, chosen in [("all", records), (f"top {TOP:.0%} by score", top)]:
            t = tally(chosen, depth_of)
            results[f"{name} ({label})"] = {"records": len(chosen), **t}
            md.append(row(f"{name} ({label})", len(chosen), t))
            sums = pooled.setdefault(label, {"records": 0})
            for k, v in {"records": len(chosen), **t}.items():
                sums[k] = sums.get(k, 0) + v
    ranking = ["", "GT-free ranking of the records by their agreement with the rule, against QANet's score "
               "(gap share of the random→upper AUC gap):", "",
               "| set | records | the rule's agreement | QANet score |", "|---|---|---|---|"]
    keys = {"rule": [], "score": [], "quality": []}
    for name, (rule, score_of, quality) in ranked.items():
        ranking.append(f"| {name} | {len(quality)} | {fmt(gap_share(rule, quality))} | {fmt(gap_share(score_of, quality))} |")
        if len(quality) > 1:
            keys["rule"] += rule
            keys["score"] += score_of
            keys["quality"] += quality
    ranking.append(f"| pooled | {len(keys['quality'])} | {fmt(gap_share(keys['rule'], keys['quality']))} | "
                   f"{fmt(gap_share(keys['score'], keys['quality']))} |")
    results["ranking"] = {n: {"rule": gap_share(r, q), "score": gap_share(sc, q)} for n, (r, sc, q) in ranked.items()}
    for label, t in pooled.items():
        results[f"pooled ({label})"] = t
        md.append(row(f"pooled, by pairs ({label})", t["records"], t))
    md += ranking
    (args.out / "rule_pairs.md").write_text("\n".join(md) + "\n")
    (args.out / "rule_pairs.json").write_text(json.dumps(results, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
