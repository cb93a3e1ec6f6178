"""Shared helpers of the benchmark scripts: the local virtualenv with the PyPI anchors,
building depthmine's binaries, medians."""
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / "bench" / ".venv"
OUT = ROOT / "bench" / "out"
PINS = ["numpy", "opencv-python-headless==5.1.*", "pycolmap==4.2.1", "poselib==2.0.5"]


def ensure_venv():
    """Re-executes the calling script inside bench/.venv, creating it and installing the pins."""
    py = VENV / "bin" / "python"
    if not py.exists():
        subprocess.check_call([sys.executable, "-m", "venv", str(VENV)])
    if Path(sys.executable).resolve() != py.resolve() or os.environ.get("DEPTHMINE_BENCH_VENV") != "1":
        subprocess.check_call([str(py), "-m", "pip", "install", "-q", *PINS])
        os.environ["DEPTHMINE_BENCH_VENV"] = "1"
        os.execv(str(py), [str(py), *sys.argv])


def sh(*args, **kw):
    return subprocess.check_call([str(a) for a in args], **kw)


# The quick start's (and CI's) build: a benchmark built with other packages or features would
# resolve other features for the shared crates and rebuild burn and OpenCV's bindings (minutes).
WORKSPACE_BUILD = ["--workspace", "--features", "depthmine-features/kornia"]


def build():
    """Builds the workspace as the quick start does (release; a no-op when it is built) and
    returns the folder of its binaries (depthmine, depthmine-bench); with $DEPTHMINE_BIN_DIR set,
    that folder's binaries, without calling cargo (e.g. while another build holds the target)."""
    if os.environ.get("DEPTHMINE_BIN_DIR"):
        return Path(os.environ["DEPTHMINE_BIN_DIR"])
    sh("cargo", "build", "--release", "-q", *WORKSPACE_BUILD, cwd=ROOT)
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release"


def median(v):
    v = sorted(x for x in v if x is not None and not math.isnan(x))
    if not v:
        return float("nan")
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def nanmean(v):
    """Mean of the values that are not NaN (NaN when none is)."""
    v = [x for x in v if x is not None and not math.isnan(x)]
    return sum(v) / len(v) if v else float("nan")


def timed(fn, reps):
    """Median wall time of `reps` calls of fn (ms) and the last result."""
    times, out = [], None
    for _ in range(reps):
        t = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t) * 1e3)
    return median(times), out
