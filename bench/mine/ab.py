#!/usr/bin/env python3
"""Paired A/B of two depthmine binaries: CPU seconds (user + system) of `depthmine mine CLIP
--jobs 1`, the two run in turn REPS times per clip, so that a VM's slow phases hit both alike.
Prints per clip the median CPU of each, the median of the per-pair ratios B/A (the figure to
quote on a noisy machine), in how many pairs B was faster, and a digest of each side's last
output (annotations and images): equal digests mean the change did not move a written byte.

Usage: python3 bench/mine/ab.py A_BINARY B_BINARY CLIP[,CLIP...] [--reps 9]
(e.g. a copy of target/release/depthmine built before a change, and the one after).
"""
import argparse
import hashlib
import resource
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path


def mine_cpu_s(binary, clip, out):
    shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.check_call([binary, "-q", "mine", clip, "--out", str(out), "--jobs", "1", "--no-progress"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def output_digest(out):
    files = sorted(p for p in out.rglob("*") if p.suffix in (".npy", ".jpg") and p.parent.parent.name in ("annotations", "images"))
    h = hashlib.sha256()
    for p in files:
        h.update(str(p.relative_to(out)).encode())
        h.update(p.read_bytes())
    return f"{h.hexdigest()[:12]} ({len(files)} files)"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("clips", help="comma-separated video files")
    ap.add_argument("--reps", type=int, default=9)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="depthmine-ab-") as tmp:
        out_a, out_b = Path(tmp) / "a", Path(tmp) / "b"
        for clip in args.clips.split(","):
            ta, tb = [], []
            for _ in range(args.reps):
                ta.append(mine_cpu_s(args.a, clip, out_a))
                tb.append(mine_cpu_s(args.b, clip, out_b))
            ratios = [b / a for a, b in zip(ta, tb)]
            faster = sum(b < a for a, b in zip(ta, tb))
            print(f"{Path(clip).name}: A {statistics.median(ta):.3f} s, B {statistics.median(tb):.3f} s, "
                  f"paired B/A {statistics.median(ratios):.3f} (B faster in {faster} of {args.reps}); "
                  f"output A {output_digest(out_a)}, B {output_digest(out_b)}")


if __name__ == "__main__":
    main()
