#!/usr/bin/env python3
"""Generator realism ablation (the real-data issue, item 2): does QANet trained on renders that
went through a real video codec rank real reconstructions better?

The synthetic training sequences (seeds 1000-1119, built as scripts/build-synthetic-set.sh
builds them) are encoded as H.264 and decoded back (scripts/h264-sequences.sh: libx264 at CRF
--crf, 4:2:0, bit-exact flags), so SIFT, matching and the
two-view step see compression artefacts as on real footage; depth and poses are unchanged.
`qanet build-set` makes records of them with the same flags, QANet is trained on them per seed,
and each model is evaluated as bench/real/pseudo.py evaluates: the (clean) synthetic test set and
every real RGB-D set, beside the same run on the clean renders.

--offcentre DX,DY first crops every sequence by DX columns and DY rows, off-centre by a
per-sequence amount (scripts/offcentre-sequences.sh): the principal point is then not the image
centre, as on real cameras, while SfM assumes it is.

--synth "FLAGS" first renders the training sequences again (same seeds, same scenes) with those
extra `depthmine synth` flags, e.g. "--distortion 0.1" (radial lens distortion) or
"--rolling-shutter 0.8" (a rolling shutter), whose amounts each sequence draws from its seed.

--build-seed N samples the training pairs with another seed (default 1000): the same renders and
codec, other pairs — a control for how much resampling alone moves the real figures.

--mix SET,... also trains on those record sets (folders under --data, e.g. train,train-h264-crf35),
concatenated with the coded one; records of one sequence share its name in every set, so a
sequence stays on one side of the train/validation split.

Usage: python3 bench/real/realism.py [--crf 28] [--vf FILTER] [--synth FLAGS] [--build-seed N] [--offcentre DX,DY] [--mix SET,...]
                                     [--seeds 0,1,2,3] [--coded-only] [--out bench/out/realism]
"""
import argparse
import json
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT, ROOT, build  # noqa: E402
from pseudo import gap_share_rows, real_set_files, synthetic_sets, train_and_evaluate  # noqa: E402
from run import run  # noqa: E402

DEFAULT_BUILD_SEED = 1000  # the seed scripts/build-synthetic-set.sh samples the shipped recipe's pairs with


def slug(text, keep=""):
    """`text` as part of a folder or file name: characters other than alphanumerics and `keep` become '-'."""
    return "".join(c if c.isalnum() or c in keep else "-" for c in text)


def render_again(cli, clean, out, flags):
    """The clean training sequences rendered again with `flags` (seeds from their names, 40 frames
    and the textures as scripts/build-synthetic-set.sh gives them); sequences already there are kept."""
    textures = ROOT.parent / "shared" / "data" / "textures"
    out.mkdir(parents=True, exist_ok=True)

    def one(seq):
        target = out / seq.name
        if (target / "rgb.txt").exists():
            return
        cmd = [cli, "-q", "synth", "--out", target, "--seed", seq.name.removeprefix("seq"), "--frames", "40",
               *(["--textures", textures] if textures.is_dir() else []), *flags]
        r = run(cmd)
        if r.returncode != 0:
            sys.exit(f"synth {seq.name}: {r.stderr}")

    with ThreadPoolExecutor(2) as pool:
        list(pool.map(one, sorted(clean.glob("seq*"))))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--crf", type=int, default=28)
    ap.add_argument("--vf", default="", help="an ffmpeg filter before encoding, e.g. noise=alls=6:allf=t (sensor noise)")
    ap.add_argument("--build-seed", type=int, default=DEFAULT_BUILD_SEED,
                    help="seed of the pairs `qanet build-set` samples (another one: a control for resampling alone)")
    ap.add_argument("--synth", default="", help="extra `depthmine synth` flags to render the training sequences with")
    ap.add_argument("--offcentre", default="", help="DX,DY: crop each sequence off-centre first")
    ap.add_argument("--mix", default="", help="SET,...: record sets under --data to train on with the coded one")
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--data", type=Path, default=ROOT / "target" / "qanet-data")
    ap.add_argument("--out", type=Path, default=OUT / "realism")
    ap.add_argument("--coded-only", action="store_true",
                    help="train only on the H.264 renders (the clean rows are bench/real/pseudo.py's GT-only rows)")
    args = ap.parse_args()
    cli = build() / "depthmine"
    args.out.mkdir(parents=True, exist_ok=True)
    clean_train, test_set = synthetic_sets(cli, args.data)
    tag = slug(args.vf)
    resampled = args.build_seed != DEFAULT_BUILD_SEED
    sequences = args.data / "train" / "sequences"
    if args.synth:
        name = slug(args.synth, keep=".").strip("-")
        tag = name + (f"-{tag}" if tag else "")
        sequences = render_again(cli, sequences, args.data / f"train-{name}" / "sequences", shlex.split(args.synth))
    if args.offcentre:
        dx, dy = (int(v) for v in args.offcentre.split(","))
        tag = f"offcentre{dx}x{dy}" + (f"-{tag}" if tag else "")
        cropped = args.data / f"train-offcentre{dx}x{dy}" / "sequences"
        subprocess.check_call(["bash", "scripts/offcentre-sequences.sh", str(sequences), str(cropped), str(dx), str(dy)],
                              cwd=ROOT)
        sequences = cropped
    coded = args.data / (f"train-h264-crf{args.crf}" + (f"-{tag}" if tag else ""))
    subprocess.check_call(["bash", "scripts/h264-sequences.sh", str(sequences), str(coded / "sequences"),
                           str(args.crf), args.vf], cwd=ROOT)
    coded_train = coded / (f"set-pairs{args.build_seed}.jsonl" if resampled else "set.jsonl")
    if resampled:
        tag += f"-pairs{args.build_seed}"
    if not coded_train.exists():
        r = run([cli, "-q", "qanet", "build-set", "--rgbd", *sorted((coded / "sequences").glob("seq*")),
                 "--pairs-per-sequence", "30", "--gap", "1:20", "--seed", str(args.build_seed), "--out", coded_train,
                 "--no-progress"])
        if r.returncode != 0:
            sys.exit(f"build-set: {r.stderr}")
    if args.mix:
        mixed = args.out / "mixed_train.jsonl"
        with open(mixed, "wb") as out:
            for path in [coded_train] + [args.data / name / "set.jsonl" for name in args.mix.split(",")]:
                out.write(path.read_bytes())
        coded_train, tag = mixed, tag + "-mix-" + args.mix.replace(",", "-")
    sets, real = real_set_files(cli, args.out / "real_sets")
    results = {}
    coded_name = ((f"rendered with {args.synth}, " if args.synth else "")
                  + f"H.264 CRF {args.crf}" + (f" after {args.vf}" if args.vf else "")
                  + (f", cropped off-centre by {args.offcentre}" if args.offcentre else "")
                  + (f", mixed with {args.mix}" if args.mix else "")
                  + (f", pairs sampled with seed {args.build_seed}" if resampled else ""))
    variants = [("clean renders", clean_train), (coded_name, coded_train)]
    for name, train_set in variants[1:] if args.coded_only else variants:
        for seed in args.seeds.split(","):
            model = args.out / f"model_{'clean' if train_set == clean_train else 'h264' + tag}_s{seed}.json"
            results.setdefault(name, []).append(train_and_evaluate(cli, model, train_set, seed, test_set, real, name))
    (args.out / "results.json").write_text(json.dumps({"crf": args.crf, "results": results}, indent=1))
    names = ["synthetic"] + [s["set"] for s in sets]
    print("| training renders | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    print("\n".join(gap_share_rows(results, names)))


if __name__ == "__main__":
    main()
