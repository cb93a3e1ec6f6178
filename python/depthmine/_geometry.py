"""Two-view reconstruction of matches, as the ``depthmine two-view`` command does it."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from . import _native


class Pose(NamedTuple):
    """``cam2_from_cam1``: ``x_cam2 = rotation @ x_cam1 + translation`` (‖translation‖ = 1)."""

    rotation: np.ndarray
    translation: np.ndarray


class TwoViewResult:
    """A reconstruction (``status == "ok"``) or a rejection (``status == "rejected"``, with
    ``rejection`` the stable code and ``reason`` the sentence).

    On success: ``cam2_from_cam1`` (:class:`Pose`), ``focal_px``, ``focal_observable``,
    ``points`` (M×3 positions in camera 1, units of the baseline), ``match_index`` (the input
    row of each point), ``inliers``, ``fundamental`` (3×3), and ``cues`` (per point:
    ``depth1``, ``depth2``, ``sampson_px``, ``tri_angle_deg``, ``reproj_error_px``,
    ``in_front``; per reconstruction: ``mean_reproj_error_px``, ``num_in_front``,
    ``ransac_trials``, ``focal_curve``, ``focal_observability``). ``report`` is the whole
    document ``depthmine two-view --json`` prints; ``record`` the JSON record QANet scores.
    """

    def __init__(self, report_json: str, record_json: Optional[str]):
        self.report: Dict[str, Any] = json.loads(report_json)
        self.record: Optional[str] = record_json
        r = self.report
        self.status: str = r["status"]
        self.num_matches: int = r["num_matches"]
        self.rejection: Optional[str] = r.get("reason_code")
        self.reason: Optional[str] = r.get("reason")
        self.cam2_from_cam1: Optional[Pose] = None
        self.focal_px: Optional[float] = None
        self.focal_observable: Optional[bool] = None
        self.points = np.zeros((0, 3))
        self.match_index = np.zeros(0, dtype=np.int64)
        self.inliers = np.zeros(0, dtype=np.int64)
        self.fundamental: Optional[np.ndarray] = None
        self.cues: Dict[str, Any] = {}
        if self.status != "ok":
            return
        pose = r["cam2_from_cam1"]
        self.cam2_from_cam1 = Pose(np.array(pose["rotation"], dtype=np.float64), np.array(pose["translation"], dtype=np.float64))
        self.focal_px = r["focal_px"]
        self.focal_observable = r["focal_observable"]
        pts = r["points"]
        self.points = np.array([p["xyz_cam1"] for p in pts], dtype=np.float64).reshape(-1, 3)
        self.match_index = np.array([p["match"] for p in pts], dtype=np.int64)
        self.inliers = np.array(r["inliers"], dtype=np.int64)
        self.fundamental = np.array(r["fundamental"], dtype=np.float64)
        self.cues = {k: np.array([p[k] for p in pts]) for k in ("depth1", "depth2", "sampson_px", "tri_angle_deg", "reproj_error_px", "in_front")}
        for k in ("mean_reproj_error_px", "num_in_front", "ransac_trials", "focal_observability"):
            self.cues[k] = r[k]
        self.cues["focal_curve"] = np.array(r["focal_curve"], dtype=np.float64).reshape(-1, 2)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __repr__(self) -> str:
        if not self.ok:
            return f"TwoViewResult(rejected: {self.rejection}, {self.num_matches} matches)"
        return f"TwoViewResult(ok: focal {self.focal_px:.1f} px, {len(self.points)} points of {self.num_matches} matches)"


def two_view(
    matches: Any,
    width: int,
    height: int,
    *,
    seed: int = 0,
    threshold_px: float = 1.0,
    policy: str = "subset",
    min_points_in_front: int = 8,
    pose_refinement: bool = True,
) -> TwoViewResult:
    """Reconstructs matches of a ``width × height`` pair: an N×4 array of ``x1, y1, x2, y2``
    in pixels (centre of the top-left pixel at 0). ``policy`` is ``"subset"`` (keep the
    outlier-free inlier set) or ``"strict"`` (reject unless every match is an inlier);
    ``threshold_px`` is the fundamental matrix's Sampson threshold; ``seed`` RANSAC's seed.
    ``pose_refinement`` refines focal and pose on the matches near F after the focal search
    (``depthmine two-view``'s default); ``False`` is the paper's pipeline, which ``mine`` uses
    and the shipped QANet was trained on.
    Raises :class:`DepthmineError` for a malformed array or invalid options."""
    m = np.asarray(matches, dtype=np.float64)
    if m.ndim != 2 or m.shape[1] != 4:
        raise _native.DepthmineError(f"matches must be an N×4 array of x1, y1, x2, y2, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise _native.DepthmineError("matches hold NaN or infinite coordinates")
    data = np.ascontiguousarray(m, dtype="<f8").tobytes()
    report, record = _native.two_view(data, m.shape[0], int(width), int(height), int(seed), float(threshold_px), str(policy), int(min_points_in_front), bool(pose_refinement))
    return TwoViewResult(report, record)


def read_matches(path: "os.PathLike[str] | str") -> Tuple[np.ndarray, int, int]:
    """A matches file (``depthmine match`` writes them): ``(N×4 array, width, height)``."""
    w, h, data, n = _native.read_matches(os.fspath(path))
    return np.frombuffer(data, dtype="<f8").reshape(n, 4).copy(), w, h
