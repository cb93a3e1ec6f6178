"""WHDR, the weighted human disagreement rate of a depth map on ordinal point pairs."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native


def whdr(depth_map: Any, pairs: Any) -> float:
    """WHDR in % of an H×W depth map (larger = farther) on 5×N pairs (y_A, x_A, y_B, x_B in
    [0, 1], r = +1 when A is farther, −1 when closer): the share of ordinal pairs whose
    predicted order disagrees (a tie counts as a disagreement; r = 0 pairs are not counted).
    NaN when no pair is ordinal. The same code as ``depthmine depth eval``."""
    d = np.asarray(depth_map, dtype=np.float32)
    p = np.asarray(pairs, dtype=np.float32)
    if d.ndim != 2 or d.size == 0:
        raise _native.DepthmineError(f"depth_map must be a non-empty H×W array, got shape {d.shape}")
    if p.ndim != 2 or p.shape[0] != 5:
        raise _native.DepthmineError(f"pairs must be a 5×N array, got shape {p.shape}")
    value, _ = _native.whdr(np.ascontiguousarray(d, "<f4").tobytes(), d.shape[0], d.shape[1], np.ascontiguousarray(p, "<f4").tobytes(), p.shape[1])
    return value
