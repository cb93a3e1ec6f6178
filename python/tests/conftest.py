"""Fixtures of the Python suite: the depthmine binary (to compare with) and a mined demo set.

The binary is $DEPTHMINE_BIN, else $CARGO_TARGET_DIR/release/depthmine, else the repository's
target/release/depthmine, else `depthmine` on PATH. Every input is rendered by `depthmine demo`,
so the suite needs no data from outside the repository.
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _binary():
    candidates = [os.environ.get("DEPTHMINE_BIN")]
    target = os.environ.get("CARGO_TARGET_DIR")
    if target:
        candidates.append(os.path.join(target, "release", "depthmine"))
    candidates += [str(REPO / "target" / "release" / "depthmine"), shutil.which("depthmine")]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    return None


@pytest.fixture(scope="session")
def depthmine_bin():
    b = _binary()
    if b is None:
        pytest.skip("no depthmine binary (cargo build --release, or set DEPTHMINE_BIN)")
    return b


def run(binary, *args):
    out = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture(scope="session")
def demo_dataset(depthmine_bin, tmp_path_factory):
    """`depthmine demo`'s mined dataset (three synthetic clips)."""
    out = tmp_path_factory.mktemp("demo") / "ds"
    run(depthmine_bin, "demo", "--out", out)
    assert (out / "index.csv").is_file()
    return out
